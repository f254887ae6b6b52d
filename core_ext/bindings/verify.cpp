// noisepaint._verify: what the tests and benchmarks check _core against. Not used by the
// application; built beside _core so that the tests of a fresh install have it.
//
//   reference(params, domain, points, ...)   samples evaluated the plain way (gabor/reference.h)
//   varying_reference(params, points, ...)   varying noise the readable way (gabor/varying.h)
//   setups(params, domain, footprints, ...)  each fast set-up beside the reference set-up
//   impulses(keys, js, dim, poisson)         generate's vectorised draws beside reference_impulse's
//   lagae2009(points, ...)                   the straightforward algorithm of Lagae et al. 2009
//   scaling_probe(samples, threads)          register-resident arithmetic through run()'s threads
//   worley_reference(points, frequency, seed) Worley noise point by point (lattice/worley.h's
//                                            worley), beside _core's lanes
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "noisepaint/gabor.h"
#include "noisepaint/gabor/reference.h"
#include "noisepaint/lagae2009.h"
#include "noisepaint/lattice/worley.h"
#include "run.h"
#include "voxels.h"

namespace nb = nanobind;
using namespace nb::literals;
namespace gb = noisepaint::gabor;
using noisepaint::bindings::In;
using noisepaint::bindings::run;

namespace {

using Array = nb::ndarray<nb::numpy, double>;

Array make_array(std::vector<double>&& data, std::initializer_list<size_t> shape) {
    auto* owned = new std::vector<double>(std::move(data));
    nb::capsule owner(owned, [](void* p) noexcept { delete static_cast<std::vector<double>*>(p); });
    return Array(owned->data(), shape.size(), shape.begin(), owner);
}

// The model's parameters from a dict of the GaborParams fields (the tests pass GaborNoise's).
gb::Params params_of(const nb::dict& d) {
    gb::Params p;
    for (auto [key, value] : d) {
        const std::string k = nb::cast<std::string>(key);
        if (k == "frequency") p.frequency = nb::cast<double>(value);
        else if (k == "bandwidth") p.bandwidth = nb::cast<double>(value);
        else if (k == "orientation") p.orientation = nb::cast<double>(value);
        else if (k == "isotropy") p.isotropy = nb::cast<double>(value);
        else if (k == "impulses") p.impulses = nb::cast<double>(value);
        else if (k == "impulses_3d") p.impulses_3d = nb::cast<double>(value);
        else if (k == "process") p.process = nb::cast<int>(value);
        else if (k == "seed") p.seed = nb::cast<uint64_t>(value);
        else if (k == "filter_sigma") p.filter_sigma = nb::cast<double>(value);
        else if (k == "zero_phase") p.zero_phase = nb::cast<bool>(value);
        else if (k == "phase_offset") p.phase_offset = nb::cast<double>(value);
        else if (k == "axis") {
            auto axis = nb::cast<nb::sequence>(value);
            for (int i = 0; i < 3; ++i) p.axis[i] = nb::cast<double>(axis[i]);
        } else {
            throw nb::value_error(("unknown Gabor parameter " + k).c_str());
        }
    }
    return p;
}

const double* data_or_null(const std::optional<nb::ndarray<const double, nb::c_contig, nb::device::cpu>>& a) {
    return a ? a->data() : nullptr;
}

// The fields of a set-up that a sum reads, as doubles, symmetric matrices in full (lane set-ups
// write only the upper triangles the 3D loops read), and the frequency map of plain kernels as
// the sum applies it (LE = f0 I - kappa QE).
template <int D>
struct Fields {
    std::vector<double> M, ext, amp, m, e_half, LE, QE, r2, surviving, ok, zero;
    void add(const gb::Prepared<D>& P, bool accepted) {
        const gb::Setup<D>& st = P.st;
        ok.push_back(accepted ? 1.0 : 0.0);
        zero.push_back(P.zero ? 1.0 : 0.0);
        for (int i = 0; i < D; ++i)
            for (int j = 0; j < D; ++j) M.push_back(st.M[std::min(i, j) * D + std::max(i, j)]);
        for (int i = 0; i < D; ++i) ext.push_back(st.ext[i]);
        amp.push_back(P.amp);
        for (int i = 0; i < D; ++i) m.push_back(st.m[i]);
        e_half.push_back(st.e_half);
        double qe[9];
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) qe[i * 3 + j] = st.QE[std::min(i, j) * 3 + std::max(i, j)];
        if (D == 2) qe[2] = qe[5] = qe[6] = qe[7] = qe[8] = 0.0;
        for (double v : qe) QE.push_back(v);
        for (int i = 0; i < D; ++i)
            for (int j = 0; j < 3; ++j) {
                double le = st.LE[i * 3 + j];
                if (D == 3 && st.plain) le = (i == j ? st.f0 : 0.0) - st.kappa * qe[i * 3 + j];
                if (D == 2 && j == 2) le = 0.0;
                LE.push_back(le);
            }
        r2.push_back(D == 3 ? st.r2 : 0.0);
        surviving.push_back(P.surviving);
    }
    void into(nb::dict& out, const char* prefix) {
        const size_t n = ok.size();
        const auto key = [&](const char* name) { return std::string(prefix) + name; };
        out[key("M").c_str()] = make_array(std::move(M), {n, size_t(D), size_t(D)});
        out[key("ext").c_str()] = make_array(std::move(ext), {n, size_t(D)});
        out[key("amp").c_str()] = make_array(std::move(amp), {n});
        out[key("m").c_str()] = make_array(std::move(m), {n, size_t(D)});
        out[key("e_half").c_str()] = make_array(std::move(e_half), {n});
        out[key("LE").c_str()] = make_array(std::move(LE), {n, size_t(D), 3});
        out[key("QE").c_str()] = make_array(std::move(QE), {n, 3, 3});
        out[key("r2").c_str()] = make_array(std::move(r2), {n});
        out[key("surviving").c_str()] = make_array(std::move(surviving), {n});
        out[key("ok").c_str()] = make_array(std::move(ok), {n});
        out[key("zero").c_str()] = make_array(std::move(zero), {n});
    }
};

// 2D: the lanes of uv without a Jacobian, or the straight set-ups of uv with one (its coarser level).
nb::dict setups_2d(const gb::Model& model, const double* F, const double* J, size_t n) {
    Fields<2> fast, ref;
    const gb::GenSpec& spec = model.spec_angle;
    gb::SetupLanes2 L;
    for (size_t b = 0; b < n; b += gb::kSetupLanes) {
        const int cnt = static_cast<int>(std::min<size_t>(gb::kSetupLanes, n - b));
        if (!J) {
            double mu[3] = {0, 0, 0}, Amu[3];
            gb::aligned_frequency<2>(model.fr_uv, model.A2, mu, Amu);
            for (int j = 0; j < gb::kSetupLanes; ++j)
                for (int k = 0; k < 4; ++k) L.F[k][j] = F[4 * (b + std::min(j, cnt - 1)) + k];
            gb::filter_lanes(model, model.fr_uv.var, mu, L);
        }
        for (int j = 0; j < cnt; ++j) {
            const double* Fi = F + 4 * (b + j);
            gb::Prepared<2> pf, pr;
            if (!J) {
                if (L.ok[j]) gb::unpack_lane_2d(model, spec, model.fr_uv, true, L, j, false, pf);
                fast.add(pf, L.ok[j] != 0);
                gb::prepare_reference<2>(model, spec, model.g2.cell, 0, model.A2, model.SG2, Fi, model.fr_uv, true, pr);
            } else {
                gb::UvLobe lobe;
                if (gb::uv_jacobian_lobe(model, J + 4 * (b + j), lobe) != 1)
                    throw nb::value_error("setups: the jacobians must be usable (finite, not degenerate)");
                const bool ok = gb::prepare_filtered_fast<2>(model, spec, lobe.cell[0], lobe.level[0], lobe.A, lobe.SG,
                                                             Fi, lobe.fr, true, pf);
                fast.add(pf, ok);
                gb::prepare_reference<2>(model, spec, lobe.cell[0], lobe.level[0], lobe.A, lobe.SG, Fi, lobe.fr, true,
                                         pr);
            }
            ref.add(pr, true);
        }
    }
    nb::dict out;
    fast.into(out, "fast_");
    ref.into(out, "ref_");
    return out;
}

// 3D: the lanes of solid samples (normals null) or of surface samples (directions null: isotropic).
nb::dict setups_3d(const gb::Model& model, const double* F, const double* N, const double* Dd, size_t n) {
    Fields<3> fast, ref;
    gb::SetupLanes3 L;
    std::vector<gb::Frequency<3>> frames(gb::kSetupLanes);
    std::vector<gb::GenSpec> specs(gb::kSetupLanes);
    for (size_t b = 0; b < n; b += gb::kSetupLanes) {
        const int cnt = static_cast<int>(std::min<size_t>(gb::kSetupLanes, n - b));
        int kind = gb::kAlignedLanes;
        for (int j = 0; j < gb::kSetupLanes; ++j) {
            const size_t i = b + std::min(j, cnt - 1);
            if (N) {
                if (!gb::surface_basis(model, N + 3 * i, Dd ? Dd + 3 * i : nullptr, frames[j], specs[j]))
                    throw nb::value_error("setups: every direction needs a tangential part");
                kind = !Dd ? gb::kPlainLanes : model.p.isotropy > 0.0 ? gb::kFramedLanes : gb::kAlignedLanes;
            } else {
                frames[j] = model.fr_solid;
                specs[j] = model.spec_solid;
                kind = model.fr_solid.var ? gb::kPlainLanes : gb::kAlignedLanes;
            }
            double mu[3], Amu[3];
            gb::aligned_frequency<3>(frames[j], model.A3, mu, Amu);
            for (int k = 0; k < 3; ++k) L.mu[k][j] = static_cast<float>(mu[k]);
            for (int k = 0; k < 3; ++k) {
                L.E[2 * k][j] = static_cast<float>(frames[j].E[3 * k]);
                L.E[2 * k + 1][j] = static_cast<float>(frames[j].E[3 * k + 1]);
            }
            for (int k = 0; k < 6; ++k) L.F[k][j] = static_cast<float>(F[6 * i + k]);
        }
        gb::filter_lanes(model, kind, L);
        for (int j = 0; j < cnt; ++j) {
            gb::Prepared<3> pf, pr;
            if (L.ok[j]) gb::unpack_lane_3d(model, specs[j], frames[j], true, L, j, false, pf);
            fast.add(pf, L.ok[j] != 0);
            gb::prepare_reference<3>(model, specs[j], model.g3.cell, 0, model.A3, model.SG3, F + 6 * (b + j), frames[j],
                                     true, pr);
            ref.add(pr, true);
        }
    }
    nb::dict out;
    fast.into(out, "fast_");
    ref.into(out, "ref_");
    return out;
}

// The work of one sample of scaling_probe: 8 x 16 independent multiply-adds, 32 rounds, on
// values that stay in registers (no memory traffic, nothing shared between threads): what one
// core can do, to set a 2-thread ratio beside.
float probe_sample(size_t i) {
    float a[8][16];
    for (int k = 0; k < 8; ++k)
        for (int l = 0; l < 16; ++l) a[k][l] = static_cast<float>(i & 1023) * 1e-6f + 1e-3f * (k * 16 + l);
    for (int round = 0; round < 32; ++round)
#pragma GCC unroll 8
        for (int k = 0; k < 8; ++k)
#pragma omp simd
            for (int l = 0; l < 16; ++l) a[k][l] = a[k][l] * 0.999f + 1e-3f;
#pragma GCC unroll 8
    for (int k = 1; k < 8; ++k)
#pragma omp simd
        for (int l = 0; l < 16; ++l) a[0][l] += a[k][l];
    float sum = 0.0f;
    for (int l = 0; l < 16; ++l) sum += a[0][l];
    return sum;
}

}  // namespace

NB_MODULE(_verify, m) {
    m.doc() = "What noisepaint's tests and benchmarks check the kernels against; not used by the application.";

    using Opt = std::optional<nb::ndarray<const double, nb::c_contig, nb::device::cpu>>;

    m.def(
        "reference",
        [](const nb::dict& params, const std::string& domain, nb::ndarray<const double, nb::c_contig, nb::device::cpu> pts,
           Opt jacobians, Opt footprints, Opt normals, Opt directions, std::optional<int> threads) {
            const gb::Model model(params_of(params));
            const size_t n = pts.shape(0);
            const double* x = pts.data();
            const double* J = data_or_null(jacobians);
            const double* F = data_or_null(footprints);
            const double* N = data_or_null(normals);
            const double* Dd = data_or_null(directions);
            const int dim = domain == "uv" ? 2 : 3;
            if (domain != "uv" && domain != "solid" && domain != "surface")
                throw nb::value_error("domain must be uv, solid or surface");
            if (domain == "surface" && !N) throw nb::value_error("surface samples need normals");
            std::vector<double> values(n), var(n);
            {
                nb::gil_scoped_release release;
                noisepaint::parallel_for(
                    n, noisepaint::bindings::resolve_threads(threads), 64,
                    [&](size_t begin, size_t end, int) {
                        for (size_t i = begin; i < end; ++i) {
                            const double* Fi = F ? F + 2 * dim * i : nullptr;
                            if (domain == "uv")
                                values[i] = gb::reference_uv(model, x + 2 * i, J ? J + 4 * i : nullptr, Fi, &var[i]);
                            else if (domain == "solid")
                                values[i] = gb::reference_solid(model, x + 3 * i, Fi, &var[i]);
                            else
                                values[i] = gb::reference_surface(model, x + 3 * i, N + 3 * i, Dd ? Dd + 3 * i : nullptr,
                                                                  Fi, &var[i]);
                        }
                    },
                    [] { return false; });
            }
            return nb::make_tuple(make_array(std::move(values), {n}), make_array(std::move(var), {n}));
        },
        "params"_a, "domain"_a, "points"_a, "jacobians"_a.none() = nb::none(), "footprints"_a.none() = nb::none(),
        "normals"_a.none() = nb::none(), "directions"_a.none() = nb::none(), "threads"_a.none() = nb::none(),
        "(values, surviving variance) in double: every impulse near each sample, summed plainly.");

    m.def(
        "varying_reference",
        [](const nb::dict& params, In<-1, 3> pts, std::optional<In<-1, 3>> nrm, std::optional<In<-1, 3>> dirs,
           std::optional<In<-1, 3, 2>> fp, noisepaint::bindings::Voxels value, noisepaint::bindings::Voxels low,
           noisepaint::bindings::Voxels high, In<3> origin, double h, double reach, double lo, double hi,
           std::optional<noisepaint::bindings::DirectionArray> dir_value, In<3> dir_origin, double dir_h, bool lines,
           std::optional<noisepaint::bindings::Voxels> iso_value, std::optional<noisepaint::bindings::Voxels> iso_low,
           std::optional<noisepaint::bindings::Voxels> iso_high, In<3> iso_origin, double iso_h, double iso_reach,
           std::optional<noisepaint::bindings::RatioGrids> ratio_grids, std::optional<int> threads) {
            const gb::Model model(params_of(params));
            const size_t n = pts.shape(0);
            if ((nrm && nrm->shape(0) != n) || (dirs && dirs->shape(0) != n) || (fp && fp->shape(0) != n))
                throw nb::value_error("every per-sample array must have one row per point");
            const auto field = noisepaint::bindings::voxel_field(value, low, high, origin, h, reach, lo, hi);
            gb::DirectionVoxels dirfield;
            if (dir_value) dirfield = noisepaint::bindings::direction_voxels(*dir_value, dir_origin, dir_h, lines);
            const gb::DirectionVoxels* dirs_at = dir_value && nrm ? &dirfield : nullptr;
            const auto iso =
                noisepaint::bindings::isotropy_field(iso_value, iso_low, iso_high, iso_origin, iso_h, iso_reach);
            const auto ratio = noisepaint::bindings::ratio_field(ratio_grids);
            const double* x = pts.data();
            const double* N = nrm ? nrm->data() : nullptr;
            const double* D = dirs ? dirs->data() : nullptr;
            const double* F = fp ? fp->data() : nullptr;
            std::vector<double> values(n), var(n);
            {
                nb::gil_scoped_release release;
                noisepaint::parallel_for(
                    n, noisepaint::bindings::resolve_threads(threads), 16,
                    [&](size_t begin, size_t end, int) {
                        for (size_t i = begin; i < end; ++i)
                            values[i] = gb::eval_varying(model, x + 3 * i, N ? N + 3 * i : nullptr,
                                                         D ? D + 3 * i : nullptr, F ? F + 6 * i : nullptr, field,
                                                         &var[i], dirs_at, iso.get(), ratio.get());
                    },
                    [] { return false; });
            }
            return nb::make_tuple(make_array(std::move(values), {n}), make_array(std::move(var), {n}));
        },
        "params"_a, "points"_a, "normals"_a.none(), "directions"_a.none(), "footprints"_a.none(), "value"_a, "low"_a,
        "high"_a, "origin"_a, "h"_a, "reach"_a, "lo"_a, "hi"_a, "direction_value"_a.none(), "direction_origin"_a,
        "direction_h"_a, "lines"_a, "iso_value"_a.none(), "iso_low"_a.none(), "iso_high"_a.none(), "iso_origin"_a,
        "iso_h"_a, "iso_reach"_a, "ratio"_a.none() = nb::none(), "threads"_a.none() = nb::none(),
        "(values, surviving variance) of varying noise in double, every impulse drawn and its fields read afresh "
        "(gabor/varying.h: what the fast path is checked against).");

    m.def(
        "setups",
        [](const nb::dict& params, const std::string& domain, nb::ndarray<const double, nb::c_contig, nb::device::cpu> fp,
           Opt jacobians, Opt normals, Opt directions) {
            const gb::Model model(params_of(params));
            const size_t n = fp.shape(0);
            if (domain == "uv") return setups_2d(model, fp.data(), data_or_null(jacobians), n);
            if (domain == "solid") return setups_3d(model, fp.data(), nullptr, nullptr, n);
            if (domain == "surface") {
                if (!normals) throw nb::value_error("surface set-ups need normals");
                return setups_3d(model, fp.data(), normals->data(), data_or_null(directions), n);
            }
            throw nb::value_error("domain must be uv, solid or surface");
        },
        "params"_a, "domain"_a, "footprints"_a, "jacobians"_a.none() = nb::none(), "normals"_a.none() = nb::none(),
        "directions"_a.none() = nb::none(),
        "Each sample's fast set-up (vector lanes; for uv with jacobians the straight set-ups) and reference set-up: "
        "a dict of fast_* and ref_* arrays (M, ext, amp, m, e_half, LE, QE, r2, surviving, ok, zero).");

    m.def(
        "impulses",
        [](nb::ndarray<const uint32_t, nb::ndim<1>, nb::c_contig, nb::device::cpu> keys,
           nb::ndarray<const uint32_t, nb::ndim<1>, nb::c_contig, nb::device::cpu> js, int dim, bool poisson) {
            const size_t n = keys.shape(0);
            if (js.shape(0) != n) throw nb::value_error("keys and js must have one length");
            if (dim != 2 && dim != 3) throw nb::value_error("dim must be 2 or 3");
            gb::Batch b;
            b.resize(n);
            std::memcpy(b.key.data(), keys.data(), n * sizeof(uint32_t));
            std::memcpy(b.j.data(), js.data(), n * sizeof(uint32_t));
            if (dim == 2) gb::generate<2>(poisson, false, 0.0f, b); else gb::generate<3>(poisson, false, 0.0f, b);
            std::vector<double> fast, ref;
            for (size_t i = 0; i < n; ++i) {
                const float f[7] = {b.jit[0][i], b.jit[1][i], b.jit[2][i], b.ph[i], b.w[i], b.v[0][i], b.v[1][i]};
                const gb::ReferenceImpulse im = gb::reference_impulse(keys.data()[i], js.data()[i], dim, poisson);
                const float r[7] = {im.jit[0], im.jit[1], im.jit[2], im.ph, im.w, im.u0, im.u1};
                for (int k = 0; k < 7; ++k) {
                    fast.push_back(f[k]);
                    ref.push_back(r[k]);
                }
            }
            return nb::make_tuple(make_array(std::move(fast), {n, 7}), make_array(std::move(ref), {n, 7}));
        },
        "keys"_a, "js"_a, "dim"_a, "poisson"_a,
        "(generate's draws, reference_impulse's draws), each (n, 7): jitter x3, phase, weight, two uniforms.");

    m.def(
        "cell_keys",
        [](nb::ndarray<const int64_t, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu> cells,
           nb::ndarray<const int32_t, nb::ndim<1>, nb::c_contig, nb::device::cpu> levels, uint64_t seed) {
            const size_t n = cells.shape(0);
            if (levels.shape(0) != n) throw nb::value_error("cells and levels must have one length");
            const uint64_t sk = noisepaint::seed_key(seed);
            auto* out = new uint64_t[n];
            for (size_t i = 0; i < n; ++i) {
                const int64_t* c = cells.data() + 3 * i;
                out[i] = noisepaint::cell_key(c[0], c[1], c[2], levels.data()[i], sk);
            }
            nb::capsule owner(out, [](void* p) noexcept { delete[] static_cast<uint64_t*>(p); });
            return nb::ndarray<nb::numpy, uint64_t, nb::ndim<1>>(out, {n}, owner);
        },
        "cells"_a, "levels"_a, "seed"_a, "hash.h's cell_key of each (cell, level) under a seed: the identity tags.");

    m.def(
        "lagae2009",
        [](nb::ndarray<const double, nb::shape<-1, -1>, nb::c_contig, nb::device::cpu> pts, double frequency,
           double bandwidth, double orientation, bool isotropic, double impulses, uint64_t seed,
           std::optional<int> threads) {
            const size_t dim = pts.shape(1);
            if (dim != 2 && dim != 3) throw nb::value_error("points must be (n, 2) or (n, 3)");
            namespace lg = noisepaint::lagae2009;
            const auto base = lg::make_baseline(int(dim), frequency, bandwidth, orientation, isotropic, impulses, seed);
            const double* x = pts.data();
            nb::tuple res = run(pts.shape(0), threads, false,
                                [&](size_t begin, size_t end, uint64_t, gb::Scratch&, float* values, float*, gb::Scratch*) {
                                    for (size_t i = begin; i < end; ++i) {
                                        const double* p = x + dim * i;
                                        values[i] = static_cast<float>(dim == 2 ? lg::baseline_2d(base, p[0], p[1])
                                                                                : lg::baseline_3d(base, p[0], p[1], p[2]));
                                    }
                                });
            return nb::object(res[0]);
        },
        "points"_a, "frequency"_a, "bandwidth"_a, "orientation"_a, "isotropic"_a, "impulses"_a = 64.0,
        "seed"_a = 0, "threads"_a.none() = nb::none(),
        "The plain Lagae et al. 2009 algorithm (Poisson process, 3^d cells, libm): the benchmark baseline.");

    m.def(
        "worley_reference",
        [](nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu> pts, double frequency,
           uint64_t seed) {
            const size_t n = pts.shape(0);
            const int dim = static_cast<int>(pts.shape(1));
            if (dim != 2 && dim != 3) throw nb::value_error("points must be (n, 2) or (n, 3)");
            const uint64_t seed_k = noisepaint::seed_key(seed);
            const double* x = pts.data();
            std::vector<double> out(n);
            for (size_t i = 0; i < n; ++i) {
                double p[3] = {0, 0, 0};
                for (int a = 0; a < dim; ++a) p[a] = x[dim * i + a] * frequency;
                namespace L = noisepaint::lattice;
                out[i] = dim == 3 ? L::worley<3>(p, seed_k) : L::worley<2>(p, seed_k);
            }
            auto* data = new double[n];
            std::memcpy(data, out.data(), n * sizeof(double));
            nb::capsule owner(data, [](void* q) noexcept { delete[] static_cast<double*>(q); });
            return nb::ndarray<nb::numpy, double, nb::ndim<1>>(data, {n}, owner);
        },
        "points"_a, "frequency"_a, "seed"_a,
        "Worley F1 point by point with the scalar search (3^d block, then the 5^d shell), in double.");

    m.def(
        "scaling_probe",
        [](size_t samples, std::optional<int> threads) {
            nb::tuple res = run(samples, threads, false,
                                [&](size_t begin, size_t end, uint64_t, gb::Scratch&, float* values, float*, gb::Scratch*) {
                                    for (size_t i = begin; i < end; ++i) values[i] = probe_sample(i);
                                });
            return nb::object(res[0]);
        },
        "samples"_a, "threads"_a.none() = nb::none(),
        "Pure arithmetic per 'sample' (register-resident multiply-adds, no memory traffic) through the same "
        "threads, chunks and output as the noise calls: the benchmarks' measure of how far this machine "
        "scales from 1 to 2 threads at that moment.");
}

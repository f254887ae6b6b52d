// The lattice noises (noisepaint/lattice/): Perlin, simplex, value and Worley, 2D and 3D.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>

#include "noisepaint/anisotropic.h"
#include "noisepaint/lattice/better_gradient.h"
#include "noisepaint/lattice/perlin.h"
#include "noisepaint/lattice/simplex.h"
#include "noisepaint/lattice/value.h"
#include "noisepaint/lattice/worley.h"
#include "noisepaint/sparse_convolution.h"
#include "noisepaint/wavelet.h"
#include "run.h"

namespace nb = nanobind;
using namespace nb::literals;
using noisepaint::bindings::Coords;
using noisepaint::bindings::run;
using noisepaint::gabor::Scratch;

namespace {

using Points = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

// noise(p, dim, i) at every point i times `frequency` (p), in parallel: float32 (n,), NaN where a point
// is not finite; the points' shape, the frequency and the coordinates' range checked.
template <class Noise>
nb::object evaluate_points(const Points& pts, double frequency, std::optional<int> threads, Noise&& noise) {
    const int dim = static_cast<int>(pts.shape(1));
    if (dim != 2 && dim != 3) throw nb::value_error("points must be (n, 2) or (n, 3)");
    if (!(frequency > 0.0) || !std::isfinite(frequency)) throw nb::value_error("frequency must be > 0 and finite");
    const double* x = pts.data();
    const Coords coords{"points", x, dim, frequency};
    nb::tuple out = run(
        pts.shape(0), threads, false,
        [&](size_t begin, size_t end, uint64_t, Scratch&, float* values, float*, Scratch*) {
            for (size_t i = begin; i < end; ++i) {
                double p[3] = {0, 0, 0};
                bool finite = true;
                for (int a = 0; a < dim; ++a) {
                    p[a] = x[dim * i + a] * frequency;
                    finite = finite && std::isfinite(p[a]);
                }
                values[i] = finite ? static_cast<float>(noise(p, dim, i)) : NAN;
            }
        },
        false, &coords);
    return nb::object(out[0]);
}

// As evaluate_points for a noise of points alone in a loop specialised for D dimensions: no
// branch on the dimension or around the call (a non-finite point is evaluated at the origin and
// its value replaced by NaN). The compiler does not vectorise it (the body has inner loops), but
// this loop, with its omp simd hint, measured 1.3-1.6x as fast for value noise.
template <int D, class Noise>
nb::object evaluate_points_simd(const Points& pts, double frequency, std::optional<int> threads, Noise&& noise) {
    if (!(frequency > 0.0) || !std::isfinite(frequency)) throw nb::value_error("frequency must be > 0 and finite");
    const double* x = pts.data();
    const Coords coords{"points", x, D, frequency};
    nb::tuple out = run(
        pts.shape(0), threads, false,
        [&](size_t begin, size_t end, uint64_t, Scratch&, float* values, float*, Scratch*) {
#pragma omp simd
            for (size_t i = begin; i < end; ++i) {
                double p[D];
                bool finite = true;
                for (int a = 0; a < D; ++a) {
                    p[a] = x[D * i + a] * frequency;
                    finite = finite && std::isfinite(p[a]);
                }
                for (int a = 0; a < D; ++a) p[a] = finite ? p[a] : 0.0;
                const float v = static_cast<float>(noise(p));
                values[i] = finite ? v : NAN;
            }
        },
        false, &coords);
    return nb::object(out[0]);
}

// As evaluate_points for a noise that takes N points at once (noise(p, v): p N rows of D, v N
// values): the points in groups of N, the last group padded with the origin, non-finite points
// evaluated at the origin and their values replaced by NaN.
template <int D, int N, class Noise>
nb::object evaluate_lanes(const Points& pts, double frequency, std::optional<int> threads, Noise&& noise) {
    if (!(frequency > 0.0) || !std::isfinite(frequency)) throw nb::value_error("frequency must be > 0 and finite");
    const double* x = pts.data();
    const Coords coords{"points", x, D, frequency};
    nb::tuple out = run(
        pts.shape(0), threads, false,
        [&](size_t begin, size_t end, uint64_t, Scratch&, float* values, float*, Scratch*) {
            for (size_t b = begin; b < end; b += N) {
                const int n = static_cast<int>(std::min<size_t>(N, end - b));
                double p[N * D] = {}, v[N];
                bool finite[N];
                for (int l = 0; l < n; ++l) {
                    finite[l] = true;
                    for (int a = 0; a < D; ++a) {
                        p[D * l + a] = x[D * (b + l) + a] * frequency;
                        finite[l] = finite[l] && std::isfinite(p[D * l + a]);
                    }
                    if (!finite[l])
                        for (int a = 0; a < D; ++a) p[D * l + a] = 0.0;
                }
                noise(p, v);
                for (int l = 0; l < n; ++l) values[b + l] = finite[l] ? static_cast<float>(v[l]) : NAN;
            }
        },
        false, &coords);
    return nb::object(out[0]);
}

}  // namespace

void bind_lattice(nb::module_& m) {
    m.def(
        "lattice_noise",
        [](const std::string& family, Points pts, double frequency, uint64_t seed, std::optional<int> threads) {
            namespace L = noisepaint::lattice;
            const bool three = pts.shape(1) == 3;
            const uint64_t seed_k = noisepaint::seed_key(seed);
            // each family's function called directly in the loop (inlined), not through a pointer
            const auto with = [&](auto noise) {
                return evaluate_points(pts, frequency, threads,
                                       [&](const double* p, int, size_t) { return noise(p, seed_k); });
            };
            // the branch-free families in loops specialised for 2 or 3 columns (others: the shape error)
            const auto simd = [&](auto noise2, auto noise3) {
                if (pts.shape(1) == 3)
                    return evaluate_points_simd<3>(pts, frequency, threads,
                                                   [&](const double* p) { return noise3(p, seed_k); });
                if (pts.shape(1) == 2)
                    return evaluate_points_simd<2>(pts, frequency, threads,
                                                   [&](const double* p) { return noise2(p, seed_k); });
                return with(noise2);
            };
            if (family == "perlin")
                return simd([](const double* p, uint64_t s) { return L::perlin2(p, s); },
                            [](const double* p, uint64_t s) { return L::perlin3(p, s); });
            if (family == "simplex")
                return simd([](const double* p, uint64_t s) { return L::simplex2(p, s); },
                            [](const double* p, uint64_t s) { return L::simplex3(p, s); });
            if (family == "value")
                return simd([](const double* p, uint64_t s) { return L::value2(p, s); },
                            [](const double* p, uint64_t s) { return L::value3(p, s); });
            if (family == "worley") {  // the 3^d block in lanes; the few points it leaves open, one by one
                const auto lanes = [&](auto dim) {
                    constexpr int D = decltype(dim)::value;
                    return evaluate_lanes<D, L::kLanes>(
                        pts, frequency, threads, [&](const double* p, double* v) {
                            bool exact[L::kLanes];
                            L::worley_block_lanes<D>(p, seed_k, v, exact);
                            for (int l = 0; l < L::kLanes; ++l)
                                if (!exact[l]) v[l] = L::worley<D>(p + D * l, seed_k);
                        });
                };
                if (pts.shape(1) == 3) return lanes(std::integral_constant<int, 3>{});
                if (pts.shape(1) == 2) return lanes(std::integral_constant<int, 2>{});
                return with([](const double* p, uint64_t s) { return L::worley2(p, s); });
            }
            throw nb::value_error(
                ("no lattice noise named '" + family + "': perlin, simplex, value or worley").c_str());
        },
        "family"_a, "points"_a, "frequency"_a, "seed"_a, "threads"_a.none(),
        "A lattice noise (perlin, simplex, value, worley) at points (n, 2) or (n, 3), lattice cells of "
        "1 / frequency: float32 (n,), NaN at non-finite points.");

    m.def(
        "better_gradient_noise",
        [](Points pts, double frequency, uint64_t seed, std::optional<Points> normals, std::optional<int> threads) {
            namespace L = noisepaint::lattice;
            const L::BetterGradientTables tables(seed);
            if (!normals)
                return evaluate_points(pts, frequency, threads, [&](const double* p, int d, size_t) {
                    return d == 3 ? L::better_gradient3(p, tables) : L::better_gradient2(p, tables);
                });
            if (normals->shape(0) != pts.shape(0) || normals->shape(1) != 3 || pts.shape(1) != 3)
                throw nb::value_error("projected better gradient noise takes points and normals, both (n, 3)");
            const double* nrm = normals->data();
            return evaluate_points(pts, frequency, threads, [&](const double* p, int, size_t i) {
                const double* n = nrm + 3 * i;
                const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
                if (!(len > 0.0) || !std::isfinite(len)) return static_cast<double>(NAN);
                const double unit[3] = {n[0] / len, n[1] / len, n[2] / len};
                return L::better_gradient_projected(p, unit, tables);
            });
        },
        "points"_a, "frequency"_a, "seed"_a, "normals"_a.none(), "threads"_a.none(),
        "Better gradient noise (Kensler, Knoll and Shirley 2008) at points (n, 2) or (n, 3), lattice cells of "
        "1 / frequency; with unit normals (n, 3), its stencil projected onto each point's tangent plane.");

    using Tile = nb::ndarray<const float, nb::c_contig, nb::device::cpu>;
    using Vector = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
    // a square (n, n) or cubic (n, n, n) tile of n in 4..4096 for points of its dimension
    const auto tile_side = [](const Tile& tile, int dim) {
        const int64_t n = tile.ndim() > 0 ? static_cast<int64_t>(tile.shape(0)) : 0;
        bool ok = static_cast<int>(tile.ndim()) == dim && n >= 4 && n <= 4096;
        for (size_t a = 0; ok && a < tile.ndim(); ++a) ok = static_cast<int64_t>(tile.shape(a)) == n;
        if (!ok) throw nb::value_error("the tile must be (n, n) for 2D points or (n, n, n) for 3D ones, n in 4..4096");
        return n;
    };

    m.def(
        "wavelet_read",
        [tile_side](Tile tile, Points cells, std::optional<int> threads) {
            namespace W = noisepaint::wavelet;
            const int dim = static_cast<int>(cells.shape(1));
            const int64_t n = tile_side(tile, dim);
            const float* t = tile.data();
            if (dim == 3)
                return evaluate_points_simd<3>(cells, 1.0, threads,
                                               [&](const double* p) { return W::wavelet_read<3>(t, n, p); });
            return evaluate_points_simd<2>(cells, 1.0, threads,
                                           [&](const double* p) { return W::wavelet_read<2>(t, n, p); });
        },
        "tile"_a, "cells"_a, "threads"_a.none(),
        "Wavelet noise's tile (n, n) or (n, n, n), float32, read by quadratic B-splines at cells (k, 2) or (k, 3) "
        "(in tile cells, periodic): float32 (k,), NaN at non-finite cells.");

    m.def(
        "wavelet_projected",
        [tile_side](Tile tile, Points cells, Points normals, Vector steps, Vector weights,
                    std::optional<int> threads) {
            namespace W = noisepaint::wavelet;
            const int64_t n = tile_side(tile, 3);
            if (cells.shape(1) != 3 || normals.shape(0) != cells.shape(0) || normals.shape(1) != 3)
                throw nb::value_error("wavelet_projected takes cells and unit normals, both (k, 3)");
            if (steps.shape(0) != weights.shape(0) || steps.shape(0) < 1 || steps.shape(0) > 1024)
                throw nb::value_error("steps and weights must be 1..1024 values each, as many of one as the other");
            const float* t = tile.data();
            const double *nrm = normals.data(), *st = steps.data(), *wt = weights.data();
            const int m = static_cast<int>(steps.shape(0));
            return evaluate_points(cells, 1.0, threads, [&](const double* p, int, size_t i) {
                const double* u = nrm + 3 * i;
                if (!std::isfinite(u[0]) || !std::isfinite(u[1]) || !std::isfinite(u[2]))
                    return static_cast<double>(NAN);
                return W::wavelet_projected(t, n, p, u, st, wt, m);
            });
        },
        "tile"_a, "cells"_a, "normals"_a, "steps"_a, "weights"_a, "threads"_a.none(),
        "Wavelet noise's 3D tile integrated along unit normals: the sum of weights[s] times the tile read at "
        "cells + steps[s] normals, per cell (k, 3).");

    m.def(
        "anisotropic_noise",
        [](nb::ndarray<const float, nb::ndim<4>, nb::c_contig, nb::device::cpu> tiles, Points uv,
           std::optional<nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>> jacobians,
           std::optional<nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>> footprints,
           double frequency, double log2_sd, double orientation, double spread, double f_band, double filter_width,
           std::optional<int> threads) {
            namespace A = noisepaint::anisotropic;
            const size_t k = uv.shape(0);
            if (uv.shape(1) != 2) throw nb::value_error("uv must be (k, 2)");
            if (tiles.shape(1) != tiles.shape(2) || tiles.shape(1) < 4 || tiles.shape(0) < 1 || tiles.shape(3) < 1 ||
                tiles.shape(3) > static_cast<size_t>(A::kMaxSectors))
                throw nb::value_error("tiles must be (octaves, n, n, sectors), 1..64 sectors");
            for (const auto* a : {jacobians ? &*jacobians : nullptr, footprints ? &*footprints : nullptr})
                if (a && (a->shape(0) != k || a->shape(1) != 2 || a->shape(2) != 2))
                    throw nb::value_error("jacobians and footprints must be (k, 2, 2), as many as the uv");
            if (!(frequency > 0) || !(log2_sd > 0) || !(spread > 0) || !(f_band > 0))
                throw nb::value_error("frequency, log2_sd, spread and f_band must be > 0");
            const A::Spec spec{tiles.data(), static_cast<int>(tiles.shape(0)), static_cast<int>(tiles.shape(3)),
                               static_cast<int64_t>(tiles.shape(1)), frequency, log2_sd, orientation, spread, f_band,
                               filter_width};
            const double* x = uv.data();
            const double* J = jacobians ? jacobians->data() : nullptr;
            const double* F = footprints ? footprints->data() : nullptr;
            nb::tuple out = run(
                k, threads, true,
                [&](size_t begin, size_t end, uint64_t, Scratch&, float* values, float* var, Scratch*) {
                    for (size_t i = begin; i < end; ++i) {
                        double v, s;
                        A::anisotropic_sample(spec, x + 2 * i, J ? J + 4 * i : nullptr, F ? F + 4 * i : nullptr, &v,
                                              &s);
                        values[i] = static_cast<float>(v);
                        var[i] = static_cast<float>(s);
                    }
                });
            return out;
        },
        "tiles"_a, "uv"_a, "jacobians"_a.none(), "footprints"_a.none(), "frequency"_a, "log2_sd"_a,
        "orientation"_a, "spread"_a, "f_band"_a, "filter_width"_a, "threads"_a.none(),
        "Anisotropic noise at uv (k, 2) from its sub-band tiles (octaves, n, n, sectors), float32, with optional "
        "uv Jacobians and footprints (k, 2, 2): (values, surviving variance), float32 (k,) each.");

    m.def(
        "sparse_convolution_noise",
        [](Points pts, double frequency, uint64_t seed, const std::string& kernel, int impulses,
           std::optional<int> threads) {
            namespace S = noisepaint::sparse;
            if (impulses < 1 || impulses > 256) throw nb::value_error("impulses per cell must be in 1..256");
            S::SparseKernel kind;
            if (kernel == "lewis") kind = S::SparseKernel::Lewis;
            else if (kernel == "quartic") kind = S::SparseKernel::Quartic;
            else if (kernel == "gaussian") kind = S::SparseKernel::Gaussian;
            else throw nb::value_error(("no kernel named '" + kernel + "': lewis, quartic or gaussian").c_str());
            const int dim = static_cast<int>(pts.shape(1)) == 3 ? 3 : 2;
            const double norm = 1.0 / std::sqrt(impulses / 3.0 * S::kernel_energy(kind, dim));
            const uint64_t seed_k = noisepaint::seed_key(seed);
            return evaluate_points(pts, frequency, threads, [&](const double* p, int d, size_t) {
                return d == 3 ? S::sparse_convolution<3>(p, impulses, kind, norm, seed_k)
                              : S::sparse_convolution<2>(p, impulses, kind, norm, seed_k);
            });
        },
        "points"_a, "frequency"_a, "seed"_a, "kernel"_a, "impulses"_a, "threads"_a.none(),
        "Sparse convolution noise (Lewis 1989) at points (n, 2) or (n, 3): `impulses` random-weight kernels "
        "(lewis, quartic, gaussian) per cell of side 1 / frequency, the kernel radius; unit variance.");
}

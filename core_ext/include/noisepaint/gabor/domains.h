// noisepaint/gabor/domains.h — the three domains: uv, solid and surface samples.
//
//   eval_uv(model, uv, J, F, call, sc, var, sc_odd)     2D noise in texture space; J (2x2, uv ->
//                                                       tangent frame) pre-distorts the kernel
//   eval_solid(model, x, F, call, sc, var)              3D noise
//   eval_surface(model, x, n, d, F, call, sc, var)      2D kernels in the tangent plane at x from a
//                                                       3D impulse process; d a direction or null
//   run_uv, run_solid, run_surface                      runs of samples: the same values, faster
//
// Each domain turns its sample into the lobe's frequency precision A (and covariance SG), the
// frequency basis E (impulse orientation -> frequency vector) and the impulse grid, then stages
// and finishes one level (uv with a Jacobian: two density levels, blended).
// ------------------------------------------------------------------------------------------
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "staging.h"

namespace noisepaint::gabor {

// uv: J row-major 2x2 (d tangent_i / d uv_j) or null; F row-major 2x2 (d uv_i / d pixel_j) or null.
// sc_odd: with a Jacobian, the scratch for odd density levels (null: sc for both). A sample
// sums two levels; in a scratch each, both keep their gathered impulses, set-up memo and derived
// terms from one sample to the next (sharing one, they would evict each other's on every
// sample). The scratches only skip work: values are the same either way.

// uv without a Jacobian, the first step: -1 for a non-finite sample.
// rest_known: a later sample of a run (stage_level).
NOISEPAINT_INLINE int stage_uv(const Model& model, const double* uv, const double* F, uint64_t call, Scratch& sc,
                               bool want_var, bool rest_known = false) {
    if (!std::isfinite(uv[0]) || !std::isfinite(uv[1])) return -1;
    return stage_level<2>(model, model.spec_angle, model.g2.cell, 0, model.A2, model.SG2, F, model.fr_uv, call, sc,
                          want_var, rest_known);
}

// The second step of a single-level sample (uv without Jacobian, solid, surface): NaN when its
// stage found nothing to sum (staged < 0), else the level's sum times its normalisation.
template <int D>
NOISEPAINT_INLINE float finish_sample(const Model& model, double norm, int staged, const double* x, const double* n,
                                      uint64_t call, Scratch& sc, float* var_out) {
    if (staged < 0) {
        if (var_out) *var_out = NAN;
        return NAN;
    }
    const Grid& g = D == 2 ? model.g2 : model.g3;
    return static_cast<float>(norm) * finish_level<D>(model, g, staged, x, n, call, sc, var_out);
}

NOISEPAINT_INLINE float finish_uv(const Model& model, int staged, const double* uv, uint64_t call, Scratch& sc,
                                  float* var_out) {
    return finish_sample<2>(model, model.g2.norm, staged, uv, nullptr, call, sc, var_out);
}

inline void run_uv(const Model& model, const double* uv, const double* F, size_t begin, size_t end, uint64_t call,
                   Scratch& sc, float* values, float* var);

inline float eval_uv(const Model& model, const double* uv, const double* J, const double* F,
                     uint64_t call, Scratch& sc, float* var_out, Scratch* sc_odd = nullptr) {
    if (!J) {  // a run of one: filtered set-ups are computed in lanes (run_points_lanes)
        float value = 0.0f;
        run_uv(model, uv, F, 0, 1, call, sc, &value, var_out);
        return value;
    }
    if (!std::isfinite(uv[0]) || !std::isfinite(uv[1])) {
        if (var_out) *var_out = NAN;
        return NAN;
    }
    const Grid& g = model.g2;
    double Jm[4];
    bool finite = true;
    for (int k = 0; k < 4; ++k) {
        Jm[k] = J[k];
        finite = finite && std::isfinite(Jm[k]);
    }
    if (!finite) {
        if (var_out) *var_out = NAN;
        return NAN;
    }
    const double detJ = std::fabs(Jm[0] * Jm[3] - Jm[1] * Jm[2]);
    const double scale2 = Jm[0] * Jm[0] + Jm[1] * Jm[1] + Jm[2] * Jm[2] + Jm[3] * Jm[3];
    if (!(detJ < 1e300) || !(scale2 < 1e300)) {  // an area factor no impulse density can follow, or overflow
        if (var_out) *var_out = NAN;
        return NAN;
    }
    if (!(detJ > 1e-12 * scale2) || !(detJ > 1e-300)) {  // degenerate map: no surface to texture
        if (var_out) *var_out = 0.0f;
        return 0.0f;
    }
    double A[4], SG[4];
    Frequency<2> fr;
    uv_lobe(model, Jm, A, SG, fr);
    const GenSpec& spec = model.spec_angle;
    // impulse density follows the area factor |det J|: blend the two levels of density 2^k
    // around it (cells 2^(-k/2) of the plain ones) with variance-preserving weights, continuous
    // in J. Steps of 2, not 4: the pair then costs 1.5-3 plain kernels' worth, not 2-5
    double t;
    const int k = split_log2(detJ, &t);  // log2 |det J| = k + t, t in [0, 1)
    // the finer level's cells are 2^(-(k+1)/2) of the plain ones: the sample is
    // |uv| F0 sqrt(2^(k+1)) of their periods from the origin
    if (!(std::max(std::fabs(uv[0]), std::fabs(uv[1])) * model.p.frequency * std::sqrt(pow2i(k + 1)) < kMaxPeriods)) {
        if (var_out) *var_out = NAN;
        return NAN;
    }
    double wa, wb;
    quarter_sincos(t, &wa, &wb);
    double out = 0.0;
    const double weights[2] = {wa, wb};
    for (int l = 0; l < 2; ++l) {
        if (weights[l] == 0.0) continue;
        const int level = k + l;  // cells 2^(-level/2) of the plain ones
        const int half = level >> 1;  // floor(level / 2)
        const double cell = g.cell * pow2i(-half) * (level & 1 ? 0.7071067811865476 : 1.0);
        const double norm = g.norm * std::sqrt(detJ * pow2i(-level));
        out += weights[l] * norm *
               eval_level<2>(model, g, spec, uv, cell, k + l, A, SG, F, fr, call,
                             ((k + l) & 1) && sc_odd ? *sc_odd : sc, l == 0 ? var_out : nullptr);
    }
    return static_cast<float>(out);
}

inline bool finite3(const double* v) {
    return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

// solid: F row-major 3x2 (d x_i / d pixel_j) or null.
NOISEPAINT_INLINE int stage_solid(const Model& model, const double* x, const double* F, uint64_t call, Scratch& sc,
                                  bool want_var, bool rest_known = false) {
    if (!finite3(x)) return -1;
    return stage_level<3>(model, model.spec_solid, model.g3.cell, 0, model.A3, model.SG3, F, model.fr_solid, call, sc,
                          want_var, rest_known);
}

NOISEPAINT_INLINE float finish_solid(const Model& model, int staged, const double* x, uint64_t call, Scratch& sc,
                                     float* var_out) {
    return finish_sample<3>(model, model.g3.norm, staged, x, nullptr, call, sc, var_out);
}

inline void run_solid(const Model& model, const double* x, const double* F, size_t begin, size_t end, uint64_t call,
                      Scratch& sc, float* values, float* var);

inline float eval_solid(const Model& model, const double* x, const double* F, uint64_t call,
                        Scratch& sc, float* var_out) {
    float value = 0.0f;  // a run of one: filtered set-ups are computed in lanes (run_points_lanes)
    run_solid(model, x, F, 0, 1, call, sc, &value, var_out);
    return value;
}

// The tangent frame of a surface sample (n a nonzero normal, d a direction or null: surface_basis),
// memoised in the scratch while normal and direction repeat (a plane, a flat region); returns
// whether it repeated. fm.degenerate: d has no tangential part.
NOISEPAINT_INLINE bool surface_frame(const Model& model, const double* n, const double* d, uint64_t call, Scratch& sc) {
    auto& fm = sc.frame;
    const bool same_frame = fm.matches(n, d, call);
    if (!same_frame) {
        fm.set(n, d, call);
        fm.valid = true;
        fm.degenerate = !surface_basis(model, n, d, fm.fr, fm.spec);
        ++fm.stamp;
    }
    return same_frame;
}

// in_run: a later sample of a run; with the frame repeating, the set-up's rest is known to.
NOISEPAINT_INLINE int stage_surface(const Model& model, const double* x, const double* n, const double* d,
                                    const double* F, uint64_t call, Scratch& sc, bool want_var, bool in_run = false) {
    if (!finite3(x) || !finite3(n) || (d && !finite3(d))) return -1;
    const bool same_frame = surface_frame(model, n, d, call, sc);
    const auto& fm = sc.frame;
    if (fm.degenerate) return -1;
    return stage_level<3>(model, fm.spec, model.g3.cell, 0, model.A3, model.SG3, F, fm.fr, call, sc, want_var,
                          in_run && same_frame);
}

// d: as given to stage_surface (isotropic kernels are projected exactly when it is null).
NOISEPAINT_INLINE float finish_surface(const Model& model, int staged, const double* x, const double* n,
                                       const double* d, uint64_t call, Scratch& sc, float* var_out) {
    const Grid& g = model.g3;
    if (d || staged < 0) return finish_sample<3>(model, g.norm, staged, x, nullptr, call, sc, var_out);
    double nn[3];
    unit_normal(n, nn);  // as stage_surface computes it
    return finish_sample<3>(model, g.norm / std::sqrt(kProjectedVariance), staged, x, nn, call, sc, var_out);
}

inline void run_surface(const Model& model, const double* x, const double* n, const double* d, const double* F,
                        size_t begin, size_t end, uint64_t call, Scratch& sc, float* values, float* var);

inline float eval_surface(const Model& model, const double* x, const double* n, const double* d,
                          const double* F, uint64_t call, Scratch& sc, float* var_out) {
    float value = 0.0f;  // a run of one: filtered set-ups are computed in lanes (run_surface_lanes)
    run_surface(model, x, n, d, F, 0, 1, call, sc, &value, var_out);
    return value;
}

// Runs of samples [begin, end) of the single-level domains: the same values as eval_* one by
// one, each sample's set-up staged before the previous sample's sum (see stage_level).
// Arrays as for eval_*, indexed by sample (F, d: null or per sample); var: null or per sample.
// uv without Jacobian (D = 2) and solid (D = 3): points x, footprints F.
template <int D>
inline void run_points(const Model& model, const double* x, const double* F, size_t begin, size_t end, uint64_t call,
                       Scratch& sc, float* values, float* var) {
    constexpr int kF = 2 * D;  // footprint entries
    run_stages(
        begin, end,
        [&](size_t i) NOISEPAINT_INLINE_LAMBDA {
            const double* Fi = F ? F + kF * i : nullptr;
            if constexpr (D == 2)
                return stage_uv(model, x + 2 * i, Fi, call, sc, var != nullptr, i > begin);
            else
                return stage_solid(model, x + 3 * i, Fi, call, sc, var != nullptr, i > begin);
        },
        [&](size_t i, int staged) NOISEPAINT_INLINE_LAMBDA {
            values[i] = finish_sample<D>(model, D == 2 ? model.g2.norm : model.g3.norm, staged, x + D * i, nullptr,
                                         call, sc, var ? var + i : nullptr);
        });
}

// Filtered uv (without Jacobian) or solid samples [begin, end): their set-ups kSetupLanes at a
// time in vector lanes (filter_lanes_2d, filter_lanes_3d), computed when a sample first needs
// them, then each sample's sum. A sample whose footprint repeats the last set-up's bit for bit
// reuses it (texels of one triangle in a bake); one the lanes decline takes the reference
// (stage_uv, stage_solid). Same values as one by one: every lane is computed alike.
template <int D>
inline void run_points_lanes(const Model& model, const double* x, const double* F, size_t begin, size_t end,
                             uint64_t call, Scratch& sc, float* values, float* var) {
    constexpr int kF = 2 * D;
    const Frequency<D>& fr = [&]() -> const Frequency<D>& {
        if constexpr (D == 2) return model.fr_uv; else return model.fr_solid;
    }();
    const GenSpec& spec = D == 2 ? model.spec_angle : model.spec_solid;
    const bool want_var = var != nullptr;
    double mu[3] = {0, 0, 0}, Amu[3];
    aligned_frequency<D>(fr, D == 2 ? model.A2 : model.A3, mu, Amu);
    const auto same_f = same_footprint<kF>;
    const uint64_t run = ++sc.lane_runs;
    int last = -1;                  // the slot of the last set-up (a memo slot)
    const double* last_f = nullptr;  // its footprint
    for (size_t b = begin; b < end; b += kSetupLanes) {
        const int n = static_cast<int>(std::min<size_t>(kSetupLanes, end - b));
        bool computed = false;  // the lanes, computed when a sample first needs them
        const auto compute = [&]() NOISEPAINT_INLINE_LAMBDA {
            auto& L = [&]() -> auto& {
                if constexpr (D == 2) return sc.lanes2; else return sc.lanes3;
            }();
            for (int j = 0; j < kSetupLanes; ++j) {
                const double* src = F + kF * (b + std::min(j, n - 1));
                for (int k = 0; k < kF; ++k) L.F[k][j] = src[k];
                if constexpr (D == 3)
                    for (int k = 0; k < 3; ++k) L.mu[k][j] = mu[k];
            }
            if constexpr (D == 2)
                filter_lanes(model, fr.var, mu, L);
            else
                filter_lanes(model, fr.var ? kPlainLanes : kAlignedLanes, L);
            computed = true;
        };
        for (int j = 0; j < n; ++j) {
            const size_t i = b + j;
            const double* xi = x + D * i;
            const double* Fi = F + kF * i;
            int staged = -1;
            const bool finite = D == 2 ? std::isfinite(xi[0]) && std::isfinite(xi[1]) : finite3(xi);
            if (finite) {
                if (last >= 0 && same_f(Fi, last_f)) {
                    staged = last;
                } else {
                    if (!computed) compute();
                    const int ok = D == 2 ? sc.lanes2.ok[j] : sc.lanes3.ok[j];
                    if (ok)
                        staged = take_lane<D>(model, spec, fr, want_var, sc, j, run, 0);
                    else if constexpr (D == 2)
                        staged = stage_uv(model, xi, Fi, call, sc, want_var);
                    else
                        staged = stage_solid(model, xi, Fi, call, sc, want_var);
                }
                if (staged >= 0) {
                    last = staged & 1;
                    last_f = Fi;
                }
            }
            values[i] = finish_sample<D>(model, D == 2 ? model.g2.norm : model.g3.norm, staged, xi, nullptr, call, sc,
                                         var ? var + i : nullptr);
        }
    }
}

inline void run_uv(const Model& model, const double* uv, const double* F, size_t begin, size_t end, uint64_t call,
                   Scratch& sc, float* values, float* var) {
    if (F)  // the lanes take every uv kernel without Jacobian (an isotropic lobe)
        run_points_lanes<2>(model, uv, F, begin, end, call, sc, values, var);
    else
        run_points<2>(model, uv, F, begin, end, call, sc, values, var);
}

inline void run_solid(const Model& model, const double* x, const double* F, size_t begin, size_t end, uint64_t call,
                      Scratch& sc, float* values, float* var) {
    if (F)
        run_points_lanes<3>(model, x, F, begin, end, call, sc, values, var);
    else
        run_points<3>(model, x, F, begin, end, call, sc, values, var);
}

// Filtered surface samples [begin, end) (kernels aligned along a direction field, with angles
// spread around it, or isotropic, projected), as run_points_lanes: each sample's frame first
// (memoised while normal and direction repeat), then the set-ups of kSetupLanes samples in vector lanes, then
// each sample's sum. A sample reuses the last set-up when its footprint repeats bit for bit and,
// for aligned kernels, its frame too (isotropic kernels use the normal only where the sum and
// the variance read it).
inline void run_surface_lanes(const Model& model, const double* x, const double* n, const double* d, const double* F,
                              size_t begin, size_t end, uint64_t call, Scratch& sc, float* values, float* var) {
    const bool want_var = var != nullptr;
    SetupLanes3& L = sc.lanes3;
    const auto same_f = same_footprint<6>;
    const uint64_t run = ++sc.lane_runs;
    const bool projected = d == nullptr;
    // isotropic: projected, E = I; with a direction field: aligned, or angles in the frame
    const int kind = projected ? kPlainLanes : model.p.isotropy > 0.0 ? kFramedLanes : kAlignedLanes;
    int last = -1;                  // the slot of the last set-up (a memo slot)
    const double* last_f = nullptr;  // its footprint
    uint64_t last_stamp = 0;         // its frame
    for (size_t b = begin; b < end; b += kSetupLanes) {
        const int cnt = static_cast<int>(std::min<size_t>(kSetupLanes, end - b));
        for (int j = 0; j < cnt; ++j) {
            const size_t i = b + j;
            auto& lf = sc.lane_frames[j];
            const double* di = d ? d + 3 * i : nullptr;
            lf.valid = false;
            lf.at = j;
            if (!finite3(x + 3 * i) || !finite3(n + 3 * i) || (di && !finite3(di))) continue;
            surface_frame(model, n + 3 * i, di, call, sc);
            const auto& fm = sc.frame;
            if (fm.degenerate) continue;
            lf.stamp = fm.stamp;
            // the frame is copied only where it changed (a plane, a flat region: never)
            for (int k = j - 1; k >= 0; --k)
                if (sc.lane_frames[k].valid) {
                    if (sc.lane_frames[k].stamp == fm.stamp) lf.at = sc.lane_frames[k].at;
                    break;
                }
            if (lf.at == j) {
                lf.fr = fm.fr;
                lf.spec = fm.spec;
            }
            lf.valid = true;
            if (kind == kAlignedLanes) {  // the frequency direction E v0
                double Amu[3], mu[3];
                aligned_frequency<3>(fm.fr, model.A3, mu, Amu);
                for (int k = 0; k < 3; ++k) L.mu[k][j] = mu[k];
            } else if (kind == kFramedLanes) {  // the frame's two columns
                for (int k = 0; k < 3; ++k) {
                    L.E[2 * k][j] = fm.fr.E[3 * k];
                    L.E[2 * k + 1][j] = fm.fr.E[3 * k + 1];
                }
            }
        }
        bool computed = false;  // the lanes, computed when a sample first needs them
        const auto compute = [&]() NOISEPAINT_INLINE_LAMBDA {
            int src = 0;  // lanes without an eligible sample repeat another lane's inputs
            for (int j = 0; j < cnt; ++j)
                if (sc.lane_frames[j].valid) src = j;
            for (int j = 0; j < kSetupLanes; ++j) {
                const int from = j < cnt && sc.lane_frames[j].valid ? j : src;
                for (int k = 0; k < 6; ++k) L.F[k][j] = F[6 * (b + from) + k];
                if (from != j) {  // the frame's inputs (an eligible lane has its own already)
                    for (int k = 0; k < 3; ++k) L.mu[k][j] = L.mu[k][from];
                    for (int k = 0; k < 6; ++k) L.E[k][j] = L.E[k][from];
                }
            }
            filter_lanes(model, kind, L);
            computed = true;
        };
        for (int j = 0; j < cnt; ++j) {
            const size_t i = b + j;
            const double* di = d ? d + 3 * i : nullptr;
            const double* Fi = F + 6 * i;
            const auto& lf = sc.lane_frames[j];
            const auto& frame = sc.lane_frames[lf.at];
            int staged = -1;
            bool lanes = true;  // a set-up from the lanes (whose reuse under a new normal is exact)
            if (lf.valid && last >= 0 && same_f(Fi, last_f) && (projected || lf.stamp == last_stamp)) {
                staged = last | (projected && want_var ? 2 : 0);  // the variance from this normal
            } else if (lf.valid) {
                if (!computed) compute();
                if (L.ok[j]) {
                    staged = take_lane<3>(model, frame.spec, frame.fr, want_var, sc, j, run, lf.stamp);
                } else {
                    lanes = false;
                    staged = stage_surface(model, x + 3 * i, n + 3 * i, di, Fi, call, sc, want_var);
                }
            } else {
                lanes = false;  // no value (non-finite, degenerate)
            }
            if (staged >= 0 && lanes) {
                last = staged & 1;
                last_f = Fi;
                last_stamp = lf.stamp;
            } else if (staged >= 0) {
                last = -1;  // a generic set-up (stage_surface reuses those itself)
            }
            values[i] = finish_surface(model, staged, x + 3 * i, n + 3 * i, di, call, sc, var ? var + i : nullptr);
        }
    }
}

inline void run_surface(const Model& model, const double* x, const double* n, const double* d, const double* F,
                        size_t begin, size_t end, uint64_t call, Scratch& sc, float* values, float* var) {
    if (F) {  // the lanes take every surface kernel (see run_surface_lanes)
        run_surface_lanes(model, x, n, d, F, begin, end, call, sc, values, var);
        return;
    }
    run_stages(
        begin, end,
        [&](size_t i) NOISEPAINT_INLINE_LAMBDA {
            return stage_surface(model, x + 3 * i, n + 3 * i, d ? d + 3 * i : nullptr, F ? F + 6 * i : nullptr, call,
                                 sc, var != nullptr, i > begin);
        },
        [&](size_t i, int staged) NOISEPAINT_INLINE_LAMBDA {
            values[i] = finish_surface(model, staged, x + 3 * i, n + 3 * i, d ? d + 3 * i : nullptr, call, sc,
                                       var ? var + i : nullptr);
        });
}

}  // namespace noisepaint::gabor

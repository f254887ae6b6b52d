// noisepaint/gabor/fast_setups.h — the filtered set-ups of filter.h, fast, for the common cases.
//
//   prepare_kernel<D>(...)        a sample's set-up: a straight set-up below when one applies,
//                                 else filter.h's prepare_reference
//   prepare_aligned_2d(...)       aligned 2D kernels (uv with a Jacobian), on named scalars
//   prepare_framed_2d(...)        2D kernels with per-impulse orientations in a frame E (uv with a
//                                 Jacobian), on named scalars
//   filter_lanes_2d / _3d(...)    kSetupLanes set-ups at once in vector lanes: uv without a
//                                 Jacobian (double), solid and surface (float); unpack_lane_2d /
//                                 _3d turn lane l into a Prepared
//
// Each computes, for its case, what prepare_reference computes: the 2D set-ups in double, to
// within a float rounding of the values the sums read, the 3D lanes in float (tests/test_setups.py
// compares each with the reference, tests/test_reference.py the values). They decline
// (return false, or ok = 0 in a lane) what they do not handle, and the reference decides: zero,
// non-finite and huge footprints.
// The 3D lobe is isotropic (A = a I), so P = a I + c F F^T (c = 4 pi^2 sigma^2) is a rank-2
// update of a I and everything follows from the 2 x 2 matrix B = I + (c / a) F^T F:
//   P^-1 = (I - (c / a) S) / a with S = F B^-1 F^T,   det P = a^3 det B,   alpha = 1 / sqrt(det B),
//   L = a P^-1 = I - (c / a) S,   Q = a I - a^2 P^-1 = c S,
// no 3 x 3 inverse. Aligned kernels along mu: m = F0 (mu - (c / a) S mu), e = F0^2 c mu^T S mu.
// ------------------------------------------------------------------------------------------
#pragma once
#include <algorithm>
#include <cmath>
#include <limits>

#include "filter.h"

namespace noisepaint::gabor {

// --- straight 2D set-ups on named scalars (uv with a Jacobian) ---------------------------------

// The footprint algebra of the straight set-ups below: P = A + c F F^T, its inverse, the
// amplitude alpha, the support's half-extents (to st.ext) and inv_cell: make_filter's
// expressions without its arrays and loops. The footprint checks are folded into the results: a
// zero footprint has no diagonal increment, a non-finite one fails the size test (written to
// fail on NaN). Returns false, for the reference, when the footprint is zero, non-finite or huge.
struct Filter2 {
    double q00, q01, q10, q11;  // P^-1
    double alpha, inv_cell;
};
NOISEPAINT_INLINE bool filter_2d(const Model& model, double cell, const double* A, const double* SG, const double* F,
                                 Setup<2>& st, Filter2& flt) {
    const double sigma = model.p.filter_sigma;
    const double c = 4.0 * kPi * kPi * sigma * sigma;
    const double i00 = F[0] * F[0] + F[1] * F[1], i01 = F[0] * F[2] + F[1] * F[3], i11 = F[2] * F[2] + F[3] * F[3];
    if (!(c > 0.0) || (i00 == 0.0 && i11 == 0.0)) return false;
    const double p00 = A[0] + c * i00, p01 = A[1] + c * i01, p10 = A[2] + c * i01, p11 = A[3] + c * i11;
    const double detP = p00 * p11 - p01 * p10;
    const double inv = 1.0 / detP;
    flt.q00 = p11 * inv;
    flt.q01 = -p01 * inv;
    flt.q10 = -p10 * inv;
    flt.q11 = p00 * inv;
    flt.alpha = 1.0 / std::sqrt((SG[0] * SG[3] - SG[1] * SG[2]) * detP);
    flt.inv_cell = 1.0 / cell;
    st.ext[0] = std::sqrt(kExtent2 * p00);
    st.ext[1] = std::sqrt(kExtent2 * p11);
    const double cells = (2.0 * st.ext[0] * flt.inv_cell + 1.0) * (2.0 * st.ext[1] * flt.inv_cell + 1.0);
    return cells <= 1024.0 && flt.alpha >= 1e-10;
}

// Aligned 2D kernels: filtered_kernel's aligned branch on named scalars.
NOISEPAINT_INLINE bool prepare_aligned_2d(const Model& model, const GenSpec& spec, double cell, int level,
                                          const double* A, const double* SG, const double* F, const Frequency<2>& fr,
                                          bool want_var, Prepared<2>& out) {
    Setup<2>& st = out.st;
    Filter2 flt;
    if (!filter_2d(model, cell, A, SG, F, st, flt)) return false;
    double mu[2], Amu[2];
    aligned_frequency<2>(fr, A, mu, Amu);
    const double F0 = model.p.frequency;
    const double m0 = flt.q00 * Amu[0] + flt.q01 * Amu[1], m1 = flt.q10 * Amu[0] + flt.q11 * Amu[1];
    st.m[0] = static_cast<float>(F0 * m0);
    st.m[1] = static_cast<float>(F0 * m1);
    const double e_aligned = F0 * F0 * std::max(Amu[0] * (mu[0] - m0) + Amu[1] * (mu[1] - m1), 0.0);
    const double Pinv[4] = {flt.q00, flt.q01, flt.q10, flt.q11};
    finish_setup<2>(spec, cell, flt.inv_cell, level, fr, Pinv, flt.alpha, true, e_aligned, out);
    out.normal_dependent = true;
    out.surviving = static_cast<float>(want_var ? flt.alpha * std::exp(-e_aligned) : 1.0);
    return true;
}

// 2D kernels with per-impulse orientations in a frame E (uv with a Jacobian and isotropy > 0: the
// lobe A and the frame from J): L = P^-1 A, Q = A - A L, LE = L E and QE = F0^2 E^T Q E, the
// reference's sums in its order (E's third column is zero).
NOISEPAINT_INLINE bool prepare_framed_2d(const Model& model, const GenSpec& spec, double cell, int level,
                                         const double* A, const double* SG, const double* F, const Frequency<2>& fr,
                                         bool want_var, Prepared<2>& out) {
    Setup<2>& st = out.st;
    Filter2 flt;
    if (!filter_2d(model, cell, A, SG, F, st, flt)) return false;
    const double F0 = model.p.frequency, F02 = F0 * F0;
    const double l00 = flt.q00 * A[0] + flt.q01 * A[2], l01 = flt.q00 * A[1] + flt.q01 * A[3];
    const double l10 = flt.q10 * A[0] + flt.q11 * A[2], l11 = flt.q10 * A[1] + flt.q11 * A[3];
    const double Q00 = A[0] - (A[0] * l00 + A[1] * l10), Q01 = A[1] - (A[0] * l01 + A[1] * l11);
    const double Q10 = A[2] - (A[2] * l00 + A[3] * l10), Q11 = A[3] - (A[2] * l01 + A[3] * l11);
    const double E00 = fr.E[0], E01 = fr.E[1], E10 = fr.E[3], E11 = fr.E[4];
    st.LE[0] = static_cast<float>(F0 * (l00 * E00 + l01 * E10));
    st.LE[1] = static_cast<float>(F0 * (l00 * E01 + l01 * E11));
    st.LE[3] = static_cast<float>(F0 * (l10 * E00 + l11 * E10));
    st.LE[4] = static_cast<float>(F0 * (l10 * E01 + l11 * E11));
    st.LE[2] = st.LE[5] = 0.0f;
    const double t00 = Q00 * E00 + Q01 * E10, t01 = Q00 * E01 + Q01 * E11;  // Q E
    const double t10 = Q10 * E00 + Q11 * E10, t11 = Q10 * E01 + Q11 * E11;
    const double QE[9] = {F02 * (E00 * t00 + E10 * t10), F02 * (E00 * t01 + E10 * t11), 0.0,
                          F02 * (E01 * t00 + E11 * t10), F02 * (E01 * t01 + E11 * t11), 0.0,
                          0.0, 0.0, 0.0};
    for (int k = 0; k < 9; ++k) {
        out.QE[k] = QE[k];
        st.QE[k] = static_cast<float>(QE[k]);
    }
    const double Pinv[4] = {flt.q00, flt.q01, flt.q10, flt.q11};
    finish_setup<2>(spec, cell, flt.inv_cell, level, fr, Pinv, flt.alpha, true, 0.0, out);
    out.normal_dependent = !fr.project;
    double surviving = 1.0;
    if (want_var) surviving = surviving_variance<2>(flt.alpha, QE, 0.0, fr, spec);
    out.surviving = static_cast<float>(surviving);
    return true;
}

// A straight 2D set-up where one applies (uv with a Jacobian: aligned, or per-impulse
// orientations in the Jacobian's frame); false, having decided nothing, where none does.
template <int D>
NOISEPAINT_INLINE bool prepare_filtered_fast(const Model& model, const GenSpec& spec, double cell, int level,
                                             const double* A, const double* SG, const double* F,
                                             const Frequency<D>& fr, bool want_var, Prepared<D>& out) {
    if constexpr (D == 2) {
        if (F && !fr.var) return prepare_aligned_2d(model, spec, cell, level, A, SG, F, fr, want_var, out);
        if (F && !fr.plain) return prepare_framed_2d(model, spec, cell, level, A, SG, F, fr, want_var, out);
    }
    return false;
}

// The set-up of a sample outside the lanes: a straight one where it applies, else the reference.
template <int D>
NOISEPAINT_INLINE void prepare_kernel(const Model& model, const GenSpec& spec, double cell, int level,
                                      const double* A, const double* SG, const double* F, const Frequency<D>& fr,
                                      bool want_var, Prepared<D>& out) {
    if (!prepare_filtered_fast<D>(model, spec, cell, level, A, SG, F, fr, want_var, out))
        prepare_reference<D>(model, spec, cell, level, A, SG, F, fr, want_var, out);
}

// --- set-ups in vector lanes ----------------------------------------------------------------

// Filtered 3D set-ups of kSetupLanes samples computed together in vector lanes
// (filter_lanes_3d; run_points_lanes, run_surface_lanes): their footprints in, per lane what the
// set-up needs. In float: 16 lanes, one AVX-512 register.
constexpr int kSetupLanes = 16;
struct alignas(64) SetupLanes3 {
    float F[6][kSetupLanes];
    float mu[3][kSetupLanes];  // aligned kernels: the frequency direction E v0 (lanes of a surface differ)
    float E[6][kSetupLanes];   // framed kernels: the frame's two columns (rows k: E[k][0], E[k][1])
    float S[6][kSetupLanes];   // F B^-1 F^T, upper triangle (00 01 02 11 12 22)
    float ext[3][kSetupLanes], alpha[kSetupLanes], e[kSetupLanes];
    float M[6][kSetupLanes], QE[6][kSetupLanes], LE[6][kSetupLanes], m[3][kSetupLanes], r2[kSetupLanes];
    int ok[kSetupLanes];
};
// ... and of uv samples without a Jacobian (filter_lanes_2d), in double (16 lanes rather than 8:
// two independent chains of dependent operations in flight instead of one)
struct alignas(64) SetupLanes2 {
    double F[4][kSetupLanes];
    double Pinv[3][kSetupLanes];  // P^-1 (00 01 11)
    double ext[2][kSetupLanes], alpha[kSetupLanes], e[kSetupLanes];
    float M[3][kSetupLanes], LE[4][kSetupLanes], QE[3][kSetupLanes], m[2][kSetupLanes], r2[kSetupLanes];
    int ok[kSetupLanes];
};

// Filtered 3D set-ups in lanes, in float: the rank-2 update above, one loop over the lanes, no
// 3 x 3 inverse. Float suffices: against the reference in double the set-ups agree to float
// rounding for footprints of moderate size, and the noise values to ~1e-6 (tests/test_setups.py).
// For the largest footprints the lanes accept (cells <= 4096: a support up to ~40-fold wider
// along an axis) cancellation in I - (c / a) S costs the envelope's form up to ~3e-3 relative
// along the most filtered direction, but there the envelope is wide and the kernel's amplitude
// 1 / sqrt(det B) below 1/30: the values do not show it. The extents are rounded up by 2^-20 so
// that the box holds the exact support. Every lane is computed alike whatever the others hold,
// and every sample the lanes accept takes them, so values do not depend on how samples are
// grouped. ok: the footprint filters (non-zero in float), is finite and of moderate size (the
// checks written to fail on NaN); otherwise the reference decides.
// Kind: kAlignedLanes (one frequency mu per lane), kPlainLanes (per-impulse orientations, E = I)
// or kFramedLanes (per-impulse angles in a per-lane frame E, 3 x 2: a surface's direction field
// with some isotropy; LE = F0 (I - (c / a) S) E, QE = F0^2 c E^T S E, 2 x 2).
constexpr int kAlignedLanes = 0, kPlainLanes = 1, kFramedLanes = 2;
template <int Kind>
__attribute__((noinline)) void filter_lanes_3d(const Model& model, SetupLanes3& o) {
    const double cd = 4.0 * kPi * kPi * model.p.filter_sigma * model.p.filter_sigma;
    const float c = static_cast<float>(cd), a = static_cast<float>(model.A3[0]);
    const float u = static_cast<float>(cd * model.SG3[0]), inv_cell = static_cast<float>(model.g3.inv_cell);
    const float F0 = static_cast<float>(model.p.frequency);
    const float m2 = static_cast<float>(2.0 * kPi * kPi * model.SG3[0]);
    const float q = static_cast<float>(model.p.frequency * model.p.frequency * cd);
    const float ex = static_cast<float>(kExtent2), up = 1.0f + 0x1p-20f;
    const float r2_scale = static_cast<float>(1.001 * kExtent2 * model.g3.inv_cell * model.g3.inv_cell);
    const int positive = cd > 0.0;
#pragma omp simd
    for (int l = 0; l < kSetupLanes; ++l) {
        const float f0 = o.F[0][l], f1 = o.F[1][l], f2 = o.F[2][l], f3 = o.F[3][l], f4 = o.F[4][l], f5 = o.F[5][l];
        const float g00 = f0 * f0 + f2 * f2 + f4 * f4, g01 = f0 * f1 + f2 * f3 + f4 * f5;
        const float g11 = f1 * f1 + f3 * f3 + f5 * f5;
        const float b00 = 1.0f + u * g00, b01 = u * g01, b11 = 1.0f + u * g11;
        const float detB = b00 * b11 - b01 * b01;
        const float alpha = 1.0f / std::sqrt(detB);
        const float e0 = std::sqrt(ex * (a + c * (f0 * f0 + f1 * f1))) * up;
        const float e1 = std::sqrt(ex * (a + c * (f2 * f2 + f3 * f3))) * up;
        const float e2 = std::sqrt(ex * (a + c * (f4 * f4 + f5 * f5))) * up;
        const float cells = (2.0f * e0 * inv_cell + 1.0f) * (2.0f * e1 * inv_cell + 1.0f) * (2.0f * e2 * inv_cell + 1.0f);
        o.ok[l] = positive & static_cast<int>(g00 != 0.0f || g11 != 0.0f) & static_cast<int>(cells <= 4096.0f) &
                  static_cast<int>(alpha >= 1e-10f);
        o.ext[0][l] = e0;
        o.ext[1][l] = e1;
        o.ext[2][l] = e2;
        o.alpha[l] = alpha;
        o.r2[l] = r2_scale * (a + c * (std::max(g00, g11) + std::fabs(g01)));
        const float inv_det = alpha * alpha;
        const float k00 = (f0 * b11 - f1 * b01) * inv_det, k01 = (f1 * b00 - f0 * b01) * inv_det;
        const float k10 = (f2 * b11 - f3 * b01) * inv_det, k11 = (f3 * b00 - f2 * b01) * inv_det;
        const float k20 = (f4 * b11 - f5 * b01) * inv_det, k21 = (f5 * b00 - f4 * b01) * inv_det;
        const float S[6] = {k00 * f0 + k01 * f1, k00 * f2 + k01 * f3, k00 * f4 + k01 * f5,
                            k10 * f2 + k11 * f3, k10 * f4 + k11 * f5, k20 * f4 + k21 * f5};
        const float diag[6] = {1, 0, 0, 1, 0, 1};
        for (int k = 0; k < 6; ++k) {
            o.S[k][l] = S[k];
            o.M[k][l] = m2 * (diag[k] - u * S[k]);
        }
        if constexpr (Kind == kPlainLanes) {  // the inner loop needs QE alone (Setup::plain)
            for (int k = 0; k < 6; ++k) o.QE[k][l] = q * S[k];
        } else if constexpr (Kind == kFramedLanes) {
            // the frame's columns x = E[:, 0], y = E[:, 1] and S x, S y
            const float x0 = o.E[0][l], y0 = o.E[1][l], x1 = o.E[2][l], y1 = o.E[3][l];
            const float x2 = o.E[4][l], y2 = o.E[5][l];
            const float sx0 = S[0] * x0 + S[1] * x1 + S[2] * x2, sy0 = S[0] * y0 + S[1] * y1 + S[2] * y2;
            const float sx1 = S[1] * x0 + S[3] * x1 + S[4] * x2, sy1 = S[1] * y0 + S[3] * y1 + S[4] * y2;
            const float sx2 = S[2] * x0 + S[4] * x1 + S[5] * x2, sy2 = S[2] * y0 + S[4] * y1 + S[5] * y2;
            o.LE[0][l] = F0 * (x0 - u * sx0);
            o.LE[1][l] = F0 * (y0 - u * sy0);
            o.LE[2][l] = F0 * (x1 - u * sx1);
            o.LE[3][l] = F0 * (y1 - u * sy1);
            o.LE[4][l] = F0 * (x2 - u * sx2);
            o.LE[5][l] = F0 * (y2 - u * sy2);
            o.QE[0][l] = q * (x0 * sx0 + x1 * sx1 + x2 * sx2);
            o.QE[1][l] = q * (x0 * sy0 + x1 * sy1 + x2 * sy2);
            o.QE[2][l] = q * (y0 * sy0 + y1 * sy1 + y2 * sy2);
        } else {
            const float u0 = o.mu[0][l], u1 = o.mu[1][l], u2 = o.mu[2][l];
            const float s0 = S[0] * u0 + S[1] * u1 + S[2] * u2;
            const float s1 = S[1] * u0 + S[3] * u1 + S[4] * u2;
            const float s2 = S[2] * u0 + S[4] * u1 + S[5] * u2;
            o.m[0][l] = F0 * (u0 - u * s0);
            o.m[1][l] = F0 * (u1 - u * s1);
            o.m[2][l] = F0 * (u2 - u * s2);
            o.e[l] = q * std::max(u0 * s0 + u1 * s1 + u2 * s2, 0.0f);
        }
    }
}

// Lane l of filter_lanes_3d as a set-up, as prepare_reference writes one, in three parts: what
// every lane set-up of a run and frame shares (unpack_shared_3d, out of line: a set-up that
// holds it already is not rewritten, see take_lane), what the lane's footprint changes
// (unpack_lane_3d, inlined into the run, the part every sample pays), and the surviving variance
// when asked for (lane_surviving_3d, out of line).
constexpr int kUpper3[6] = {0, 1, 2, 4, 5, 8};  // the entries the 3D inner loop reads of M and QE

__attribute__((noinline)) inline void unpack_shared_3d(const Model& model, const GenSpec& spec,
                                                       const Frequency<3>& fr, Prepared<3>& out) {
    Setup<3>& st = out.st;
    st.spec = spec;
    st.cell = model.g3.cell;
    st.inv_cell = model.g3.inv_cell;
    st.level = 0;
    for (int k = 0; k < 3; ++k) st.n[k] = static_cast<float>(fr.n[k]);
    st.var = fr.var;
    st.project = fr.project;
    set_plain(st, fr, model.p.frequency, model.A3[0]);
    st.hasQ = true;
    if (fr.var && !fr.plain) {  // framed: LE is 3 x 2 in the 3 x 3 layout, QE 2 x 2
        for (int k = 0; k < 3; ++k) st.LE[3 * k + 2] = 0.0f;
        st.QE[2] = st.QE[5] = st.QE[8] = 0.0f;
    }
    out.zero = false;
    out.normal_dependent = !fr.project;
    out.surviving = 1.0f;
}

// The surviving variance of lane l's kernel, in double from the lane's S (out.QE too, which
// finish_level reads for projected kernels reused under a new normal).
__attribute__((noinline)) inline float lane_surviving_3d(const Model& model, const GenSpec& spec,
                                                         const Frequency<3>& fr, const SetupLanes3& o, int l,
                                                         Prepared<3>& out) {
    static constexpr int sym[9] = {0, 1, 2, 1, 3, 4, 2, 4, 5};
    const double alpha = o.alpha[l];
    if (!fr.var) return static_cast<float>(alpha * std::exp(-o.e[l]));  // surviving_variance, aligned
    const double q = model.p.frequency * model.p.frequency * 4.0 * kPi * kPi * model.p.filter_sigma *
                     model.p.filter_sigma;
    if (fr.plain) {
        for (int k = 0; k < 9; ++k) out.QE[k] = q * o.S[sym[k]][l];
    } else {  // framed: E^T S E
        double SE[6];  // S E, rows k
        for (int k = 0; k < 3; ++k)
            for (int j = 0; j < 2; ++j)
                SE[2 * k + j] = o.S[sym[3 * k]][l] * fr.E[j] + o.S[sym[3 * k + 1]][l] * fr.E[3 + j] +
                                o.S[sym[3 * k + 2]][l] * fr.E[6 + j];
        for (int k = 0; k < 9; ++k) out.QE[k] = 0.0;
        for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 2; ++j)
                out.QE[3 * i + j] = q * (fr.E[i] * SE[j] + fr.E[3 + i] * SE[2 + j] + fr.E[6 + i] * SE[4 + j]);
    }
    return static_cast<float>(surviving_variance<3>(alpha, out.QE, 0.0, fr, spec));
}

// shared_known: out holds unpack_shared_3d's part for this run and frame already.
NOISEPAINT_INLINE void unpack_lane_3d(const Model& model, const GenSpec& spec, const Frequency<3>& fr, bool want_var,
                                      const SetupLanes3& o, int l, bool shared_known, Prepared<3>& out) {
    Setup<3>& st = out.st;
    if (!shared_known) unpack_shared_3d(model, spec, fr, out);
    for (int k = 0; k < 3; ++k) st.ext[k] = o.ext[k][l];
    st.r2 = round_r2(o.r2[l]);
    for (int k = 0; k < 6; ++k) st.M[kUpper3[k]] = o.M[k][l];
    float e_half = 0.0f;
    if (fr.var && !fr.plain) {  // framed
        for (int k = 0; k < 3; ++k) {
            st.LE[3 * k] = o.LE[2 * k][l];
            st.LE[3 * k + 1] = o.LE[2 * k + 1][l];
        }
        st.QE[0] = o.QE[0][l];
        st.QE[1] = o.QE[1][l];
        st.QE[4] = o.QE[2][l];
    } else if (fr.var) {  // plain (run_points_lanes, run_surface_lanes): QE alone, no LE
        for (int k = 0; k < 6; ++k) st.QE[kUpper3[k]] = o.QE[k][l];
    } else {
        for (int k = 0; k < 3; ++k) st.m[k] = o.m[k][l];
        e_half = static_cast<float>(0.5 * o.e[l]);
    }
    st.e_half = e_half;
    out.alpha = o.alpha[l];
    out.amp = static_cast<float>(o.alpha[l]);
    // a set-up without the variance leaves out.surviving at unpack_shared_3d's 1
    if (want_var) out.surviving = lane_surviving_3d(model, spec, fr, o, l, out);
}

// filter_lanes_3d's counterpart for uv without a Jacobian: the lobe a I (model.A2), P = a I + c F F^T,
// the expressions of prepare_aligned_2d (aligned kernels) and, for per-impulse orientations,
// LE = F0 a P^-1 E and QE = F0^2 E^T (a I - a^2 P^-1) E with the orientation frame E
// (model.fr_uv), in lanes. mu: the aligned kernels' frequency direction E v0.
template <bool Var>
__attribute__((noinline)) void filter_lanes_2d(const Model& model, const double* mu, SetupLanes2& o) {
    const double c = 4.0 * kPi * kPi * model.p.filter_sigma * model.p.filter_sigma;
    const double a = model.A2[0], detSG = model.SG2[0] * model.SG2[3], inv_cell = model.g2.inv_cell;
    const double F0 = model.p.frequency, m2 = 2.0 * kPi * kPi, ex = kExtent2;
    const double r2_scale = 1.001 * kExtent2 * inv_cell * inv_cell, u0 = a * mu[0], u1 = a * mu[1];
    // the orientation frame E (2 x 3, third column zero) of per-impulse orientations
    const double* Ef = model.fr_uv.E;
    const double E0 = Ef[0], E1 = Ef[1], E3 = Ef[3], E4 = Ef[4];
    const int positive = c > 0.0;
#pragma omp simd
    for (int l = 0; l < kSetupLanes; ++l) {
        const double f0 = o.F[0][l], f1 = o.F[1][l], f2 = o.F[2][l], f3 = o.F[3][l];
        const double i00 = f0 * f0 + f1 * f1, i01 = f0 * f2 + f1 * f3, i11 = f2 * f2 + f3 * f3;
        const double p00 = a + c * i00, p01 = c * i01, p11 = a + c * i11;
        const double detP = p00 * p11 - p01 * p01;
        const double inv = 1.0 / detP;
        const double q00 = p11 * inv, q01 = -p01 * inv, q11 = p00 * inv;
        const double alpha = 1.0 / std::sqrt(detSG * detP);
        const double e0 = std::sqrt(ex * p00), e1 = std::sqrt(ex * p11);
        const double cells = (2.0 * e0 * inv_cell + 1.0) * (2.0 * e1 * inv_cell + 1.0);
        o.ok[l] = positive & static_cast<int>(i00 != 0.0 || i11 != 0.0) & static_cast<int>(cells <= 1024.0) &
                  static_cast<int>(alpha >= 1e-10);
        o.ext[0][l] = e0;
        o.ext[1][l] = e1;
        o.alpha[l] = alpha;
        o.r2[l] = static_cast<float>(r2_scale * std::max(p00 + std::fabs(p01), std::fabs(p01) + p11));
        o.Pinv[0][l] = q00;
        o.Pinv[1][l] = q01;
        o.Pinv[2][l] = q11;
        o.M[0][l] = static_cast<float>(m2 * q00);
        o.M[1][l] = static_cast<float>(m2 * q01);
        o.M[2][l] = static_cast<float>(m2 * q11);
        if constexpr (Var) {  // LE = F0 a P^-1 E, QE = F0^2 E^T (a I - a^2 P^-1) E
            const double Q00 = a - a * a * q00, Q01 = 0.0 - a * a * q01, Q11 = a - a * a * q11;
            o.QE[0][l] = static_cast<float>(F0 * F0 * (E0 * E0 * Q00 + 2.0 * E0 * E3 * Q01 + E3 * E3 * Q11));
            o.QE[1][l] = static_cast<float>(F0 * F0 * (E0 * E1 * Q00 + (E0 * E4 + E3 * E1) * Q01 + E3 * E4 * Q11));
            o.QE[2][l] = static_cast<float>(F0 * F0 * (E1 * E1 * Q00 + 2.0 * E1 * E4 * Q01 + E4 * E4 * Q11));
            o.LE[0][l] = static_cast<float>(F0 * (a * (q00 * E0 + q01 * E3)));
            o.LE[1][l] = static_cast<float>(F0 * (a * (q00 * E1 + q01 * E4)));
            o.LE[2][l] = static_cast<float>(F0 * (a * (q01 * E0 + q11 * E3)));
            o.LE[3][l] = static_cast<float>(F0 * (a * (q01 * E1 + q11 * E4)));
        } else {
            const double m0 = q00 * u0 + q01 * u1, m1 = q01 * u0 + q11 * u1;
            o.m[0][l] = static_cast<float>(F0 * m0);
            o.m[1][l] = static_cast<float>(F0 * m1);
            o.e[l] = F0 * F0 * std::max(u0 * (mu[0] - m0) + u1 * (mu[1] - m1), 0.0);
        }
    }
}

// Lane l of filter_lanes_2d as a set-up, as prepare_reference writes one, in the three parts of
// unpack_lane_3d.
__attribute__((noinline)) inline void unpack_shared_2d(const Model& model, const GenSpec& spec,
                                                       const Frequency<2>& fr, Prepared<2>& out) {
    Setup<2>& st = out.st;
    st.spec = spec;
    st.cell = model.g2.cell;
    st.inv_cell = model.g2.inv_cell;
    st.level = 0;
    for (int k = 0; k < 3; ++k) st.n[k] = static_cast<float>(fr.n[k]);
    st.var = fr.var;
    st.project = false;
    st.hasQ = true;
    out.zero = false;
    out.normal_dependent = true;
    out.surviving = 1.0f;
}

__attribute__((noinline)) inline float lane_surviving_2d(const Model& model, const GenSpec& spec,
                                                         const Frequency<2>& fr, const SetupLanes2& o, int l) {
    const double alpha = o.alpha[l];
    if (!fr.var) return static_cast<float>(alpha * std::exp(-o.e[l]));  // surviving_variance, aligned
    // QE in double, as filter_lanes_2d
    const double F0 = model.p.frequency, a = model.A2[0];
    const double q00 = o.Pinv[0][l], q01 = o.Pinv[1][l], q11 = o.Pinv[2][l];
    const double Q00 = a - a * a * q00, Q01 = 0.0 - a * a * q01, Q11 = a - a * a * q11;
    const double E0 = fr.E[0], E1 = fr.E[1], E3 = fr.E[3], E4 = fr.E[4];
    const double qe00 = F0 * F0 * (E0 * E0 * Q00 + 2.0 * E0 * E3 * Q01 + E3 * E3 * Q11);
    const double qe01 = F0 * F0 * (E0 * E1 * Q00 + (E0 * E4 + E3 * E1) * Q01 + E3 * E4 * Q11);
    const double qe11 = F0 * F0 * (E1 * E1 * Q00 + 2.0 * E1 * E4 * Q01 + E4 * E4 * Q11);
    const double QE[9] = {qe00, qe01, 0.0, qe01, qe11, 0.0, 0.0, 0.0, 0.0};
    return static_cast<float>(surviving_variance<2>(alpha, QE, 0.0, fr, spec));
}

NOISEPAINT_INLINE void unpack_lane_2d(const Model& model, const GenSpec& spec, const Frequency<2>& fr, bool want_var,
                                      const SetupLanes2& o, int l, bool shared_known, Prepared<2>& out) {
    Setup<2>& st = out.st;
    if (!shared_known) unpack_shared_2d(model, spec, fr, out);
    st.ext[0] = o.ext[0][l];
    st.ext[1] = o.ext[1][l];
    st.r2 = round_r2(o.r2[l]);
    st.M[0] = o.M[0][l];
    st.M[1] = st.M[2] = o.M[1][l];
    st.M[3] = o.M[2][l];
    float e_half = 0.0f;
    if (fr.var) {  // only what the 2D inner loop reads (accumulate_oriented_2d)
        st.QE[0] = o.QE[0][l];
        st.QE[1] = o.QE[1][l];
        st.QE[4] = o.QE[2][l];
        st.LE[0] = o.LE[0][l];
        st.LE[1] = o.LE[1][l];
        st.LE[3] = o.LE[2][l];
        st.LE[4] = o.LE[3][l];
    } else {
        st.m[0] = o.m[0][l];
        st.m[1] = o.m[1][l];
        e_half = static_cast<float>(0.5 * o.e[l]);
    }
    st.e_half = e_half;
    out.alpha = o.alpha[l];
    out.amp = static_cast<float>(o.alpha[l]);
    if (want_var) out.surviving = lane_surviving_2d(model, spec, fr, o, l);
}

// The lane set-ups of kernels with per-impulse orientations (var) or aligned ones.
inline void filter_lanes(const Model& model, bool var, const double* mu, SetupLanes2& L) {  // uv
    if (var)
        filter_lanes_2d<true>(model, mu, L);
    else
        filter_lanes_2d<false>(model, mu, L);
}
inline void filter_lanes(const Model& model, int kind, SetupLanes3& L) {
    if (kind == kPlainLanes)
        filter_lanes_3d<kPlainLanes>(model, L);
    else if (kind == kFramedLanes)
        filter_lanes_3d<kFramedLanes>(model, L);
    else
        filter_lanes_3d<kAlignedLanes>(model, L);
}

}  // namespace noisepaint::gabor

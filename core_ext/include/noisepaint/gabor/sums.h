// noisepaint/gabor/sums.h — the sum over the impulses near a sample.
//
//   accumulate_dispatch<D>(st, sc, frac, generation)   sum of w phi(q) cos(2 pi m.d + phase) over
//                       the gathered impulses of sc for the set-up st, the sample at frac (its
//                       position in its home cell, cell units); the value before normalisation
//   directions_of(...)  impulse orientations from their two uniforms, in blocks of kLanes
//
// Every sum runs in kLanes partial sums added as a fixed tree: vectorised without reassociating
// anything, so a value does not depend on how many samples were evaluated with it. Which impulses
// are summed, in which order, and how the per-impulse terms are precomputed depend only on the
// sample (its gathered set, sub-cube, support bound and set-up), never on what the worker ran
// before: a reused term is computed by the same code as a fresh one.
// Four forms, chosen by the set-up:
//   - 3D, every kernel: the candidates of the sample's sub-cube of its home cell (candidates);
//   - 2D unfiltered: q and the phase expanded into per-impulse terms, kept while the gathered set
//     and the set-up repeat;
//   - 2D filtered, aligned: one direct pass;
//   - 2D filtered, per-impulse orientations: one direct pass with the set's directions kept.
// ------------------------------------------------------------------------------------------
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <vector>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "filter.h"
#include "impulses.h"

namespace noisepaint::gabor {

// A worker's gathered impulses and what the sums derive from them, kept while the set is.
struct SumScratch : ImpulseSet {
    // unfiltered 2D kernels: the per-impulse parts of q and of the phase, for the gathered set
    // and the kernel set-up they were computed from (see accumulate)
    std::vector<float> ex_g[2], ex_c, ex_tau, ex_m[2];
    uint64_t ex_gathered = 0, ex_setup = 0;
    int ex_dim = 0;
    // filtered 2D kernels with per-impulse orientations: every gathered impulse's direction,
    // for the gathered set they were computed from
    std::vector<float> dir[3];
    std::vector<float> dir2[2];  // cos 2t and sin 2t of the direction (cos t, sin t)
    uint64_t dir_gathered = 0;
    int dir_dim = 0;
    // 3D kernels: the gathered impulses that can lie inside the support of a sample in one
    // sub-cube of the home cell (candidates), with their directions where the kernel has
    // per-impulse ones
    std::vector<float> cd_p[3], cd_w, cd_ph, cd_u[2], cd_a[3];
    uint64_t cd_gathered = 0;
    int cd_sub = -1, cd_n = 0;
    uint32_t cd_r2 = 0;
    bool cd_dirs = false;
    void reserve_candidates(size_t count) {
        for (auto* vec : {&cd_p[0], &cd_p[1], &cd_p[2], &cd_w, &cd_ph, &cd_u[0], &cd_u[1], &cd_a[0], &cd_a[1], &cd_a[2]})
            if (vec->size() < count) vec->resize(count + count / 2);
    }
};

// The kLanes partial sums added as a fixed tree (unrolled: a loop here is a measurable share of a
// cheap sample).
NOISEPAINT_INLINE float lane_sum(float* lane) {
    static_assert(kLanes == 16, "lane_sum adds 16 partial sums");
#pragma omp simd
    for (int l = 0; l < 8; ++l) lane[l] += lane[l + 8];
#pragma omp simd
    for (int l = 0; l < 4; ++l) lane[l] += lane[l + 4];
    lane[0] += lane[2];
    lane[1] += lane[3];
    return lane[0] + lane[1];
}

// Per-sample constants of the inner loop, as floats.
struct Terms {
    float LE[9] = {0}, QE[9] = {0}, n[3] = {0, 0, 1};
    bool angle = true;
    float iso = 0.0f, axis[3] = {1, 0, 0}, perp1[3] = {0, 1, 0}, perp2[3] = {0, 0, 1};

    template <int D>
    explicit Terms(const Setup<D>& st) {
        for (int k = 0; k < D * 3; ++k) LE[k] = st.LE[k];
        for (int k = 0; k < 9; ++k) QE[k] = st.QE[k];
        for (int k = 0; k < 3; ++k) {
            n[k] = st.n[k];
            axis[k] = st.spec.axis[k];
            perp1[k] = st.spec.perp1[k];
            perp2[k] = st.spec.perp2[k];
        }
        angle = st.spec.kind == Kind::Angle;
        iso = st.spec.iso;
    }
};

// An impulse's orientation from its two uniforms: an angle spread around the first basis
// vector, or a direction on a spherical cap (for isotropic surface noise projected onto the
// tangent plane where it is used: kProjectedVariance).
// Of a kind known at compile time (no branch in a vectorised loop); impulse_direction below
// picks the kind at run time.
// Directions do not depend on the normal: isotropic surface ones are projected where they are
// used (kProjectedVariance), so they can be kept while the normal changes.
template <bool Angle>
NOISEPAINT_INLINE void impulse_direction_of_kind(const Terms& T, float u0, float u1, float& a0, float& a1,
                                                 float& a2) {
    if constexpr (Angle) {
        const float y = T.iso * (2.0f * u0 - 1.0f) * 0.25f;
        a0 = cos2pi(y);
        a1 = cos2pi(y - 0.25f);
        a2 = 0.0f;
    } else {
        const float ct = 1.0f - T.iso * u0;
        const float stt = std::sqrt(std::max(0.0f, 1.0f - ct * ct));
        const float cp = stt * cos2pi(u1), sp = stt * cos2pi(u1 - 0.25f);
        a0 = ct * T.axis[0] + cp * T.perp1[0] + sp * T.perp2[0];
        a1 = ct * T.axis[1] + cp * T.perp1[1] + sp * T.perp2[1];
        a2 = ct * T.axis[2] + cp * T.perp1[2] + sp * T.perp2[2];
    }
}

// Isotropic surface noise projects a uniform 3D direction w onto the tangent plane. Where w is
// nearly normal, the direction of its projection Pw swings round for a tiny change of the
// normal — normalised alone it would make the noise jump along curved surfaces. So the kernel
// is weighted by |Pw|^2 = sin^2(angle to the normal): it fades out exactly where its direction
// becomes unstable (continuous, and differentiable), while the direction of Pw stays uniform in
// the plane. The weight is independent of that direction, so the spectrum keeps its ring and
// the filtered variance fraction is unchanged; the variance scales by E[sin^4] = 8/15.
constexpr double kProjectedVariance = 8.0 / 15.0;
// (Applied in the 3D inner loop, accumulate: Var && Plain && Project.)

NOISEPAINT_INLINE void impulse_direction(const Terms& T, float u0, float u1, float& a0, float& a1, float& a2) {
    if (T.angle)
        impulse_direction_of_kind<true>(T, u0, u1, a0, a1, a2);
    else
        impulse_direction_of_kind<false>(T, u0, u1, a0, a1, a2);
}

// Directions of n impulses (n a multiple of kLanes) from their uniforms: one compiled body for
// every use (never inlined), in fixed blocks of kLanes, so a direction has the same bits
// whether it was computed for the whole gathered set or for the packed impulses of a sample.
inline __attribute__((noinline)) void directions_of(const Terms& terms, const float* __restrict u0,
                                             const float* __restrict u1, float* __restrict a0,
                                             float* __restrict a1, float* __restrict a2, int n) {
    const Terms T = terms;  // a local copy: the stores below cannot alias it, so the loop vectorises
    const auto run = [&](auto angle) NOISEPAINT_INLINE_LAMBDA {
        for (int base = 0; base < n; base += kLanes)
#pragma omp simd
            for (int l = 0; l < kLanes; ++l) {
                const int i = base + l;
                float d0, d1, d2;
                impulse_direction_of_kind<decltype(angle)::value>(T, u0[i], u1[i], d0, d1, d2);
                a0[i] = d0;
                a1[i] = d1;
                a2[i] = d2;
            }
    };
    if (T.angle)
        run(std::true_type{});
    else
        run(std::false_type{});
}

// 3D kernels, filtered or not. Of the ~125 impulses gathered from the home cell's box
// only ~31 lie inside one sample's support (a ball of ~1.95 cells). Testing every gathered
// impulse for every sample and packing the inside ones costs more than the terms it saves.
// Instead the sample's home cell is cut into
// kSubCells^3 sub-cubes, and the candidates of a sub-cube are the gathered impulses closer to
// it than r (st.r2: a bound on the radius of the support, rounded up to a few bits): every
// impulse inside the support of any sample in the sub-cube with a support no larger. Coherent
// samples share them (about 7 in a row of a 1024^2 grid); the sum runs over the ~45
// candidates, impulses outside the sample's own support adding an exact zero.
// Which impulses are candidates, and in which order, depends only on the gathered set, the
// sub-cube and r2, all functions of the sample: so the value does, whichever sample built them.
constexpr int kSubCells = 4;

// The candidates of the sample's sub-cube (see kSubCells), built unless the scratch holds them,
// padded with zero-weight impulses to a multiple of kLanes; Dirs: with the impulses'
// directions (directions_of on the candidates' uniforms: the same bits as on the whole set).
// Returns the padded count.
template <int D, bool Dirs>
inline int candidates(const Setup<D>& st, SumScratch& sc, const float* frac) {
    static_assert(D == 3, "candidates serve 3D kernels");
    int sub = 0;
    float lo[3];
    for (int k = 0; k < 3; ++k) {
        const int c = std::min(kSubCells - 1, static_cast<int>(frac[k] * kSubCells));
        sub = sub * kSubCells + c;
        lo[k] = static_cast<float>(c) * (1.0f / kSubCells);
    }
    uint32_t r2bits;
    std::memcpy(&r2bits, &st.r2, sizeof r2bits);
    if (sc.cd_gathered == sc.gathered && sc.cd_sub == sub && sc.cd_r2 == r2bits && sc.cd_dirs == Dirs)
        return sc.cd_n;
    const int n = static_cast<int>(sc.n);  // a multiple of kLanes
    sc.reserve_candidates(static_cast<size_t>(n) + kLanes);
    const float* __restrict p0 = sc.pos[0].data();
    const float* __restrict p1 = sc.pos[1].data();
    const float* __restrict p2 = sc.pos[2].data();
    const float* __restrict w = sc.w.data();
    const float* __restrict ph = sc.ph.data();
    const float* __restrict u0 = sc.v[0].data();
    const float* __restrict u1 = sc.v[1].data();
    float* __restrict c0 = sc.cd_p[0].data();
    float* __restrict c1 = sc.cd_p[1].data();
    float* __restrict c2 = sc.cd_p[2].data();
    float* __restrict cw = sc.cd_w.data();
    float* __restrict cph = sc.cd_ph.data();
    float* __restrict cu0 = sc.cd_u[0].data();
    float* __restrict cu1 = sc.cd_u[1].data();
    const float l0 = lo[0], l1 = lo[1], l2 = lo[2], side = 1.0f / kSubCells, r2 = st.r2;
    const float h0 = l0 + side, h1 = l1 + side, h2 = l2 + side;
    int m = 0;
#if defined(__AVX512F__)
    const __m512 zero = _mm512_setzero_ps(), vr2 = _mm512_set1_ps(r2);
    // the distance to the sub-cube along an axis: max(lo - p, p - hi, 0)
    const auto gap = [&](__m512 p, float l, float h) NOISEPAINT_INLINE_LAMBDA {
        const __m512 out = _mm512_max_ps(_mm512_sub_ps(_mm512_set1_ps(l), p), _mm512_sub_ps(p, _mm512_set1_ps(h)));
        return _mm512_max_ps(out, zero);
    };
    for (int base = 0; base < n; base += 16) {
        const __m512 x0 = _mm512_loadu_ps(p0 + base), x1 = _mm512_loadu_ps(p1 + base),
                     x2 = _mm512_loadu_ps(p2 + base);
        const __m512 g0 = gap(x0, l0, h0), g1 = gap(x1, l1, h1), g2 = gap(x2, l2, h2);
        const __m512 d2 = _mm512_fmadd_ps(g2, g2, _mm512_fmadd_ps(g1, g1, _mm512_mul_ps(g0, g0)));
        const __mmask16 keep = _mm512_cmp_ps_mask(d2, vr2, _CMP_LT_OQ);
        // compress in registers, then store whole vectors (a compressing store to memory is
        // microcoded and slow on Intel cores); the buffers have kLanes of slack
        _mm512_storeu_ps(c0 + m, _mm512_maskz_compress_ps(keep, x0));
        _mm512_storeu_ps(c1 + m, _mm512_maskz_compress_ps(keep, x1));
        _mm512_storeu_ps(c2 + m, _mm512_maskz_compress_ps(keep, x2));
        _mm512_storeu_ps(cw + m, _mm512_maskz_compress_ps(keep, _mm512_loadu_ps(w + base)));
        _mm512_storeu_ps(cph + m, _mm512_maskz_compress_ps(keep, _mm512_loadu_ps(ph + base)));
        if constexpr (Dirs) {
            _mm512_storeu_ps(cu0 + m, _mm512_maskz_compress_ps(keep, _mm512_loadu_ps(u0 + base)));
            _mm512_storeu_ps(cu1 + m, _mm512_maskz_compress_ps(keep, _mm512_loadu_ps(u1 + base)));
        }
        m += __builtin_popcount(static_cast<unsigned>(keep));
    }
    // the padding as one vector per array (the buffers have kLanes of slack past m)
    for (float* dst : {c0, c1, c2, cw, cph, cu0, cu1}) _mm512_storeu_ps(dst + m, zero);
#else
    for (int i = 0; i < n; ++i) {  // branch-free: always store, advance when kept
        const float g0 = std::max(std::max(l0 - p0[i], p0[i] - h0), 0.0f);
        const float g1 = std::max(std::max(l1 - p1[i], p1[i] - h1), 0.0f);
        const float g2 = std::max(std::max(l2 - p2[i], p2[i] - h2), 0.0f);
        const float d2 = g2 * g2 + (g1 * g1 + g0 * g0);
        c0[m] = p0[i]; c1[m] = p1[i]; c2[m] = p2[i];
        cw[m] = w[i]; cph[m] = ph[i];
        cu0[m] = u0[i]; cu1[m] = u1[i];
        m += d2 < r2 ? 1 : 0;
    }
    for (int i = m; i < m + kLanes; ++i) c0[i] = c1[i] = c2[i] = cw[i] = cph[i] = cu0[i] = cu1[i] = 0.0f;
#endif
    const int padded = (m + kLanes - 1) / kLanes * kLanes;
    if constexpr (Dirs)
        directions_of(Terms(st), cu0, cu1, sc.cd_a[0].data(), sc.cd_a[1].data(), sc.cd_a[2].data(), padded);
    sc.cd_gathered = sc.gathered;
    sc.cd_sub = sub;
    sc.cd_r2 = r2bits;
    sc.cd_dirs = Dirs;
    sc.cd_n = padded;
    return padded;
}

// Filtered 2D kernels with per-impulse orientations (uv): one direct pass over every gathered
// impulse, with the directions of the whole set kept while the set is (they are computed on
// the first sample that gathers it). In 2D about half the gathered impulses lie inside the
// support, and skipping a packing pass costs less than the terms it would save (in 3D, with a
// quarter inside, selecting candidates pays). For a = (cos t, sin t) the
// filtered amplitude's exponent a^T QE a / 2 = E0 + E1 cos 2t + E2 sin 2t, so the set keeps
// cos 2t and sin 2t too. Impulses outside the support have a zero envelope (fastmath.h).
template <int D>
inline float accumulate_oriented_2d(const Setup<D>& st, SumScratch& sc, const float* frac) {
    static_assert(D == 2, "the direct oriented pass is for 2D kernels");
    const int n = static_cast<int>(sc.n);  // a multiple of kLanes
    if (!(sc.dir_gathered == sc.gathered && sc.dir_dim == 2 && sc.dir[0].size() >= static_cast<size_t>(n))) {
        const Terms T(st);
        for (auto* vec : {&sc.dir[0], &sc.dir[1], &sc.dir[2], &sc.dir2[0], &sc.dir2[1]})
            if (vec->size() < static_cast<size_t>(n)) vec->resize(static_cast<size_t>(n) + n / 2);
        directions_of(T, sc.v[0].data(), sc.v[1].data(), sc.dir[0].data(), sc.dir[1].data(), sc.dir[2].data(), n);
        const float* __restrict a0 = sc.dir[0].data();
        const float* __restrict a1 = sc.dir[1].data();
        float* __restrict c2 = sc.dir2[0].data();
        float* __restrict s2 = sc.dir2[1].data();
#pragma omp simd
        for (int i = 0; i < n; ++i) {
            c2[i] = a0[i] * a0[i] - a1[i] * a1[i];
            s2[i] = 2.0f * a0[i] * a1[i];
        }
        sc.dir_gathered = sc.gathered;
        sc.dir_dim = 2;
    }
    // in cell units: q = d^T (cell^2 M) d, phase (cell LE a) . d, d = frac - p
    const float cell = static_cast<float>(st.cell);
    const float M0 = st.M[0] * cell * cell, M1 = 2.0f * st.M[1] * cell * cell, M3 = st.M[3] * cell * cell;
    const float L0 = st.LE[0] * cell, L1 = st.LE[1] * cell, L3 = st.LE[3] * cell, L4 = st.LE[4] * cell;
    const float E0 = 0.25f * (st.QE[0] + st.QE[4]), E1 = 0.25f * (st.QE[0] - st.QE[4]), E2 = 0.5f * st.QE[1];
    const float f0 = frac[0], f1 = frac[1];
    const float* __restrict p0 = sc.pos[0].data();
    const float* __restrict p1 = sc.pos[1].data();
    const float* __restrict w = sc.w.data();
    const float* __restrict ph = sc.ph.data();
    const float* __restrict a0 = sc.dir[0].data();
    const float* __restrict a1 = sc.dir[1].data();
    const float* __restrict c2 = sc.dir2[0].data();
    const float* __restrict s2 = sc.dir2[1].data();
    float lane[kLanes] = {0};
    for (int base = 0; base < n; base += kLanes)
#pragma omp simd
        for (int l = 0; l < kLanes; ++l) {
            const int i = base + l;
            const float dx = f0 - p0[i], dy = f1 - p1[i];
            const float q = (M0 * dx + M1 * dy) * dx + M3 * dy * dy;
            const float t = (L0 * a0[i] + L1 * a1[i]) * dx + (L3 * a0[i] + L4 * a1[i]) * dy + ph[i];
            const float half_e = E0 + E1 * c2[i] + E2 * s2[i];
            lane[l] += w[i] * window_envelope_exp(q, half_e) * cos2pi(t);
        }
    return lane_sum(lane);
}

// The sum over gathered impulses, in kLanes independent partial sums (one vector register)
// added as a fixed tree at the end: vectorised without reassociating anything, so results
// are reproducible. 3D kernels sum over the candidates of the sample's sub-cube (above), 2D ones
// over every gathered impulse.
template <int D, bool Var, bool Project, bool HasQ, bool Plain = false>
inline float accumulate(const Setup<D>& st, SumScratch& sc, const float* frac, uint64_t setup_generation) {
    float lane[kLanes] = {0};
    if constexpr (Var && HasQ && D == 2) {
        return accumulate_oriented_2d<D>(st, sc, frac);
    } else if constexpr (D == 3) {
        // 3D kernels, filtered or not: one pass over the candidates of the sample's sub-cube
        // (see kSubCells), in cell units (d = frac - p, q = d^T (cell^2 M) d, phase
        // (cell m) . d + ph); faster in 3D than the 2D expanded form over every gathered impulse.
        const int n = candidates<D, Var>(st, sc, frac);
        const float cell = static_cast<float>(st.cell), c2 = cell * cell;
        const float M0 = st.M[0] * c2, M1 = 2.0f * st.M[1] * c2, M2 = 2.0f * st.M[2] * c2;
        const float M4 = st.M[4] * c2, M5 = 2.0f * st.M[5] * c2, M8 = st.M[8] * c2;
        const float f0 = frac[0], f1 = frac[1], f2 = frac[2];
        const float* __restrict p0 = sc.cd_p[0].data();
        const float* __restrict p1 = sc.cd_p[1].data();
        const float* __restrict p2 = sc.cd_p[2].data();
        const float* __restrict w = sc.cd_w.data();
        const float* __restrict ph = sc.cd_ph.data();
        if constexpr (Var && Plain) {
            // LE = f0 I - kappa QE: with v = (QE / 2) b, the frequency (cell units) is
            // cell f0 (b - r v), r = 2 kappa / f0, and the amplitude's exponent e / 2 = b . v
            // (symmetric QE: six entries)
            const float fc = st.f0 * cell, r = 2.0f * st.kappa / st.f0;
            const float E0 = 0.5f * st.QE[0], E1 = 0.5f * st.QE[1], E2 = 0.5f * st.QE[2];
            const float E4 = 0.5f * st.QE[4], E5 = 0.5f * st.QE[5], E8 = 0.5f * st.QE[8];
            const float* __restrict a0 = sc.cd_a[0].data();
            const float* __restrict a1 = sc.cd_a[1].data();
            const float* __restrict a2 = sc.cd_a[2].data();
            for (int base = 0; base < n; base += kLanes)
#pragma omp simd
                for (int l = 0; l < kLanes; ++l) {
                    const int i = base + l;
                    const float dx = f0 - p0[i], dy = f1 - p1[i], dz = f2 - p2[i];
                    const float q = (M0 * dx + M1 * dy + M2 * dz) * dx + (M4 * dy + M5 * dz) * dy + M8 * dz * dz;
                    float b0 = a0[i], b1 = a1[i], b2 = a2[i], wi = w[i];
                    // projected kernels: b projected to the tangent plane and left unnormalised,
                    // the phase and the exponent scaled by 1 / |b| and 1 / |b|^2 at the end, so that
                    // the square root runs beside the products instead of before them. 1 / |b|^2
                    // first, then its root: the exponent (and so the exp) does not wait for the
                    // root
                    float inv = 1.0f, inv2 = 1.0f;
                    if constexpr (Project) {
                        const float* nn = st.n;
                        const float dn = b0 * nn[0] + b1 * nn[1] + b2 * nn[2];
                        b0 -= dn * nn[0];
                        b1 -= dn * nn[1];
                        b2 -= dn * nn[2];
                        const float len2 = std::max(b0 * b0 + b1 * b1 + b2 * b2, 1e-30f);
                        inv2 = 1.0f / len2;
                        inv = std::sqrt(inv2);
                        wi *= len2;  // the weight |P w|^2 (kProjectedVariance)
                    }
                    float t, half_e = 0.0f;
                    if constexpr (HasQ) {
                        const float v0 = E0 * b0 + E1 * b1 + E2 * b2;
                        const float v1 = E1 * b0 + E4 * b1 + E5 * b2;
                        const float v2 = E2 * b0 + E5 * b1 + E8 * b2;
                        t = ((b0 - r * v0) * dx + (b1 - r * v1) * dy + (b2 - r * v2) * dz) * (fc * inv) + ph[i];
                        half_e = (b0 * v0 + b1 * v1 + b2 * v2) * inv2;
                    } else {  // unfiltered: QE = 0
                        t = fc * (b0 * dx + b1 * dy + b2 * dz) * inv + ph[i];
                    }
                    lane[l] += wi * window_envelope_exp(q, half_e) * cos2pi(t);  // envelope times exp(-e/2)
                }
        } else if constexpr (Var) {
            static_assert(!Project, "projected kernels are plain (accumulate_dispatch)");
            float L[9], E[9];
            for (int k = 0; k < 9; ++k) {
                L[k] = st.LE[k] * cell;
                E[k] = st.QE[k];
            }
            const float* __restrict a0 = sc.cd_a[0].data();
            const float* __restrict a1 = sc.cd_a[1].data();
            const float* __restrict a2 = sc.cd_a[2].data();
            for (int base = 0; base < n; base += kLanes)
#pragma omp simd
                for (int l = 0; l < kLanes; ++l) {
                    const int i = base + l;
                    const float dx = f0 - p0[i], dy = f1 - p1[i], dz = f2 - p2[i];
                    const float q = (M0 * dx + M1 * dy + M2 * dz) * dx + (M4 * dy + M5 * dz) * dy + M8 * dz * dz;
                    const float b0 = a0[i], b1 = a1[i], b2 = a2[i], wi = w[i];
                    const float t = (L[0] * b0 + L[1] * b1 + L[2] * b2) * dx + (L[3] * b0 + L[4] * b1 + L[5] * b2) * dy +
                                    (L[6] * b0 + L[7] * b1 + L[8] * b2) * dz + ph[i];
                    float e = 0.0f;  // unfiltered: QE = 0
                    if constexpr (HasQ)
                        e = E[0] * b0 * b0 + E[4] * b1 * b1 + E[8] * b2 * b2 +
                            2.0f * (E[1] * b0 * b1 + E[2] * b0 * b2 + E[5] * b1 * b2);
                    lane[l] += wi * window_envelope_exp(q, 0.5f * e) * cos2pi(t);  // envelope times exp(-e/2)
                }
        } else {
            const float m0 = st.m[0] * cell, m1 = st.m[1] * cell, m2 = st.m[2] * cell, e_half = st.e_half;
            for (int base = 0; base < n; base += kLanes)
#pragma omp simd
                for (int l = 0; l < kLanes; ++l) {
                    const int i = base + l;
                    const float dx = f0 - p0[i], dy = f1 - p1[i], dz = f2 - p2[i];
                    const float q = (M0 * dx + M1 * dy + M2 * dz) * dx + (M4 * dy + M5 * dz) * dy + M8 * dz * dz;
                    const float t = m0 * dx + m1 * dy + m2 * dz + ph[i];
                    lane[l] += w[i] * window_envelope_exp(q, e_half) * cos2pi(t);
                }
        }
    } else if constexpr (HasQ) {
        // Aligned, filtered 2D kernels: the footprint, and so M and m, usually changes from sample
        // to sample; one direct pass (in cell units) is cheaper than the expansion below.
        const float cell = static_cast<float>(st.cell);
        const float f0 = frac[0], f1 = frac[1];
        const float M0 = st.M[0] * cell * cell, M1 = 2.0f * st.M[1] * cell * cell, M3 = st.M[3] * cell * cell;
        const float m0 = st.m[0] * cell, m1 = st.m[1] * cell, e_half = st.e_half;
        const int n = static_cast<int>(sc.n);
        const float* __restrict p0 = sc.pos[0].data();
        const float* __restrict p1 = sc.pos[1].data();
        const float* __restrict w = sc.w.data();
        const float* __restrict ph = sc.ph.data();
        for (int base = 0; base < n; base += kLanes)
#pragma omp simd
            for (int l = 0; l < kLanes; ++l) {
                const int i = base + l;
                const float dx = f0 - p0[i], dy = f1 - p1[i];
                const float q = (M0 * dx + M1 * dy) * dx + M3 * dy * dy;
                const float t = m0 * dx + m1 * dy + ph[i];
                lane[l] += w[i] * window_envelope_exp(q, e_half) * cos2pi(t);
            }
    } else {
        // Unfiltered 2D kernels: with p_i the impulse and f the sample in cell units, M' = cell^2 M,
        // m'_i = cell m_i, expand q = f'M'f - 2 f.(M'p_i) + p_i'M'p_i and the phase
        // m'_i.(f - p_i) + ph_i = m'_i.f + tau_i. The per-impulse parts (and, when orientations
        // vary, the impulse's frequency) depend only on the gathered set and the kernel set-up,
        // which coherent samples share: computed once for them, the loop keeps a few operations
        // per impulse. Always this form, so values do not depend on whether they were reused.
        // (In 3D the candidates' direct pass above is faster.)
        static_assert(D == 2 && !Project, "the expanded form serves unprojected 2D kernels");
        const int n = static_cast<int>(sc.n);  // a multiple of kLanes, padded with zero weights
        const float cell = static_cast<float>(st.cell);
        const float M0 = st.M[0] * cell * cell, M1 = st.M[1] * cell * cell, M2 = st.M[2] * cell * cell,
                    M3 = st.M[3] * cell * cell;
        if (sc.ex_gathered != sc.gathered || sc.ex_setup != setup_generation || sc.ex_dim != D ||
            sc.ex_c.size() < static_cast<size_t>(n)) {
            const Terms T(st);
            for (auto* vec : {&sc.ex_g[0], &sc.ex_g[1], &sc.ex_c, &sc.ex_tau, &sc.ex_m[0], &sc.ex_m[1]})
                if (vec->size() < static_cast<size_t>(n)) vec->resize(static_cast<size_t>(n) + n / 2);
            const float* __restrict p0 = sc.pos[0].data();
            const float* __restrict p1 = sc.pos[1].data();
            const float* __restrict ph = sc.ph.data();
            const float* __restrict u0 = sc.v[0].data();
            const float* __restrict u1 = sc.v[1].data();
            float* __restrict g0 = sc.ex_g[0].data();
            float* __restrict g1 = sc.ex_g[1].data();
            float* __restrict cc = sc.ex_c.data();
            float* __restrict tau = sc.ex_tau.data();
            float* __restrict e0 = sc.ex_m[0].data();
            float* __restrict e1 = sc.ex_m[1].data();
            const float mc0 = st.m[0] * cell, mc1 = st.m[1] * cell;
#pragma omp simd
            for (int i = 0; i < n; ++i) {
                const float a = p0[i], b = p1[i];
                const float x0 = M0 * a + M1 * b, x1 = M2 * a + M3 * b;
                g0[i] = -2.0f * x0;
                g1[i] = -2.0f * x1;
                cc[i] = a * x0 + b * x1;
                float m0 = mc0, m1 = mc1;
                if constexpr (Var) {
                    float d0, d1, d2;
                    impulse_direction(T, u0[i], u1[i], d0, d1, d2);
                    const float* LE = T.LE;
                    m0 = cell * (LE[0] * d0 + LE[1] * d1 + LE[2] * d2);
                    m1 = cell * (LE[3] * d0 + LE[4] * d1 + LE[5] * d2);
                }
                e0[i] = m0;
                e1[i] = m1;
                float t = ph[i] - (m0 * a + m1 * b);
                tau[i] = t - std::nearbyint(t);  // keep the phase small: full float precision
            }
            sc.ex_gathered = sc.gathered;
            sc.ex_setup = setup_generation;
            sc.ex_dim = D;
        }
        const float f0 = frac[0], f1 = frac[1];
        const float fMf = M0 * f0 * f0 + 2.0f * M1 * f0 * f1 + M3 * f1 * f1;
        const float* __restrict g0 = sc.ex_g[0].data();
        const float* __restrict g1 = sc.ex_g[1].data();
        const float* __restrict cc = sc.ex_c.data();
        const float* __restrict tau = sc.ex_tau.data();
        const float* __restrict e0 = sc.ex_m[0].data();
        const float* __restrict e1 = sc.ex_m[1].data();
        const float* __restrict w = sc.w.data();
        for (int base = 0; base < n; base += kLanes)
#pragma omp simd
            for (int l = 0; l < kLanes; ++l) {
                const int i = base + l;
                float q = fMf + cc[i] + f0 * g0[i] + f1 * g1[i];
                const float t = tau[i] + f0 * e0[i] + f1 * e1[i];
                q = std::max(q, 0.0f);  // rounding can dip just below zero at the centre
                lane[l] += w[i] * window_envelope(q) * cos2pi(t);
            }
    }
    return lane_sum(lane);
}

template <int D>
inline float accumulate_dispatch(const Setup<D>& st, SumScratch& sc, const float* frac, uint64_t setup_generation) {
    if (!st.var) {
        if (st.hasQ) return accumulate<D, false, false, true>(st, sc, frac, setup_generation);
        return accumulate<D, false, false, false>(st, sc, frac, setup_generation);
    }
    if constexpr (D == 3) {
        // isotropic surface kernels: their directions projected to the tangent plane where
        // used; they are plain (E = I)
        if (st.project)
            return st.hasQ ? accumulate<D, true, true, true, true>(st, sc, frac, setup_generation)
                           : accumulate<D, true, true, false, true>(st, sc, frac, setup_generation);
        if (st.plain)
            return st.hasQ ? accumulate<D, true, false, true, true>(st, sc, frac, setup_generation)
                           : accumulate<D, true, false, false, true>(st, sc, frac, setup_generation);
    }
    if (st.hasQ) return accumulate<D, true, false, true>(st, sc, frac, setup_generation);
    return accumulate<D, true, false, false>(st, sc, frac, setup_generation);
}

}  // namespace noisepaint::gabor

// noisepaint/gabor/filter.h — exact analytic filtering of a Gabor kernel: the readable reference.
//
//   filtered_kernel<D>(...)    a sample's filtered kernel in double: envelope form, frequency maps,
//                              amplitude, support, surviving variance (FilteredKernel)
//   prepare_reference<D>(...)  the same rounded into the Setup the sums read (float)
//   Setup<D>, Prepared<D>      what a sum needs of a sample's kernel, and the set-up around it
//
// Write one lobe of the kernel as c exp(-2 pi^2 x^T S_G x) cos(2 pi mu.x + phase): its spectrum is
// c N(f; mu, S_G) with the frequency covariance S_G = (a^2 / 2 pi) G (G = I, or J^T J in uv). The
// pixel filter is a Gaussian of covariance S_f = s^2 F F^T in the sample's domain (F the footprint,
// d sample / d pixel; s = filter_sigma pixels); its spectrum is exp(-2 pi^2 f^T S_f f). Their
// product is again a Gaussian lobe (Lagae and Drettakis 2011). In precision form, with
// A = S_G^-1 and B = 4 pi^2 S_f = 4 pi^2 s^2 F F^T:
//   P = A + B                      the filtered kernel's frequency precision
//   M = 2 pi^2 P^-1                its envelope: exp(-x^T M x), wider than the unfiltered one
//   m = P^-1 A mu = L mu           its frequency (L = P^-1 A)
//   amplitude *= sqrt(det A / det P) exp(-1/2 mu^T Q mu),  Q = A - A P^-1 A
// No inverse of S_f is needed, so rank-2 footprints of 3D noise (a pixel covers a patch of a
// plane) and rank-1 ones are exact. Per-impulse orientations mu_i = F0 E v_i keep the maps
// LE = L E and QE = F0^2 E^T Q E, applied to each impulse's v_i in the sum. A zero or non-finite
// footprint filters nothing. Every fast set-up (fast_setups.h) computes what this one does for a
// special case, and the tests compare each with it.
// ------------------------------------------------------------------------------------------
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "../linalg.h"
#include "kernel.h"
#include "surviving.h"

namespace noisepaint::gabor {

// What gathering and the sums need of a sample's kernel (floats where the inner loops read them).
template <int D>
struct Setup {
    double x[D];        // sample position
    double cell;        // cell size of this level
    double inv_cell;    // its inverse (gathering's, computed once with the set-up)
    int level = 0;
    double ext[D];      // half-extent of the kernel support's bounding box
    float M[D * D];     // envelope quadratic form
    bool var = false;   // per-impulse frequency
    bool project = false;
    bool hasQ = false;
    float n[3] = {0, 0, 1};
    float m[D] = {};         // constant frequency (after filtering)
    float e_half = 0.0f;     // aligned, filtered: the amplitude's exp(-e/2), folded into the envelope's exp
    float LE[D * 3] = {};    // var: m_i = LE v_i
    float QE[9] = {};        // var: amplitude exp(-1/2 v^T QE v)
    float r2 = 0.0f;         // 3D: a bound on the support's squared radius, in cells^2 (support_r2)
    // 3D var kernels with an isotropic lobe a I and E = I (Frequency::plain): LE = f0 I - kappa QE,
    // f0 = F0, kappa = 1 / (F0 a), so the inner loop needs only QE (see accumulate). Set-ups
    // from the lanes write only what the 3D loops read: no LE for plain kernels, no lower
    // triangles of M and QE
    bool plain = false;
    float f0 = 0.0f, kappa = 0.0f;
    GenSpec spec;       // how impulse orientations are drawn
};

// A sample's set-up: its Setup, the amplitude, and what a reused set-up needs to recompute the
// surviving variance under a new normal.
template <int D>
struct Prepared {
    Setup<D> st;
    float amp = 1.0f;
    float surviving = 1.0f;
    bool zero = false;  // filtered to its mean
    // false when nothing here but st.n depends on the normal (filtered isotropic surface kernels,
    // no variance asked for, no large-footprint decision): a new normal then only replaces st.n
    bool normal_dependent = true;
    double QE[9] = {0};   // for the surviving variance of such a kernel under a new normal
    double alpha = 1.0;
};

// Half-extent of the support along axis k of a kernel whose frequency precision is P:
// the envelope q = 2 pi^2 d^T P^-1 d reaches kQMax at d_k = sqrt(kQMax P_kk / (2 pi^2)).
constexpr double kExtent2 = kQMax / (2.0 * kPi * kPi);

// r2 rounded up to 4 mantissa bits, so that samples with nearly equal supports share their
// candidates (sums.h).
NOISEPAINT_INLINE float round_r2(float r2) {
    uint32_t bits;
    std::memcpy(&bits, &r2, sizeof bits);
    bits = (bits + 0x7ffffu) & ~0x7ffffu;
    float out;
    std::memcpy(&out, &bits, sizeof out);
    return out;
}

// A bound on the squared radius of the support whose precision is P (the envelope reaches
// kQMax at d with d^T P^-1 d = kExtent2, so |d|^2 <= kExtent2 lambda_max(P)), in cells^2, with
// lambda_max bounded by the largest absolute row sum (Gershgorin), rounded up by round_r2.
template <int D>
NOISEPAINT_INLINE float support_r2(const double* P, double inv_cell) {
    double lmax = 0.0;
    for (int i = 0; i < D; ++i) {
        double row = 0.0;
        for (int j = 0; j < D; ++j) row += std::fabs(P[i * D + j]);
        lmax = std::max(lmax, row);
    }
    return round_r2(static_cast<float>(1.001 * kExtent2 * lmax * inv_cell * inv_cell));
}

// The filter algebra of one sample, in D dimensions.
template <int D>
struct Filter {
    double P[D * D], Pinv[D * D], L[D * D], Q[D * D];
    double ext[D];  // half-extents of the support's bounding box
    double alpha = 1.0;
    bool filtered = false;
};

// P = A + 4 pi^2 sigma^2 shrink F F^T and what follows from it, for a lobe of frequency precision
// A (covariance SG = A^-1) under the footprint F (D x 2, or null: unfiltered). shrink < 1 weakens
// the filter (filtered_kernel bounds the work of huge footprints with it). NeedLQ: also L and Q,
// which only kernels with per-impulse orientations in a frame use.
template <int D, bool NeedLQ>
NOISEPAINT_INLINE void make_filter(const double* A, const double* SG, const double* F, double sigma, double shrink,
                                   Filter<D>& out) {
    for (int k = 0; k < D * D; ++k) out.P[k] = A[k];
    out.filtered = false;
    if (F) {
        bool finite = true, zero = true;
        for (int k = 0; k < D * 2; ++k) {
            finite = finite && std::isfinite(F[k]);
            zero = zero && F[k] == 0.0;
        }
        const double c = 4.0 * kPi * kPi * sigma * sigma * shrink;
        if (finite && !zero && c > 0.0) {  // a zero or non-finite footprint filters nothing
            for (int i = 0; i < D; ++i)
                for (int j = 0; j < D; ++j)
                    out.P[i * D + j] += c * (F[i * 2] * F[j * 2] + F[i * 2 + 1] * F[j * 2 + 1]);
            out.filtered = true;
        }
    }
    for (int k = 0; k < D; ++k) out.ext[k] = std::sqrt(kExtent2 * out.P[k * D + k]);
    if (!out.filtered) {  // the unfiltered kernel: nothing to invert
        for (int k = 0; k < D * D; ++k) {
            out.Pinv[k] = SG[k];
            out.L[k] = (k % (D + 1) == 0) ? 1.0 : 0.0;
            out.Q[k] = 0.0;
        }
        out.alpha = 1.0;
        return;
    }
    const double detP = inverse_sym<D>(out.P, out.Pinv);
    const double detSG = D == 2 ? SG[0] * SG[3] - SG[1] * SG[2]
                                : SG[0] * (SG[4] * SG[8] - SG[5] * SG[7]) - SG[1] * (SG[3] * SG[8] - SG[5] * SG[6]) +
                                      SG[2] * (SG[3] * SG[7] - SG[4] * SG[6]);
    out.alpha = 1.0 / std::sqrt(detSG * detP);  // sqrt(det A / det P), det A = 1 / det SG
    if constexpr (!NeedLQ) return;
    mat_mul<D, D>(out.Pinv, A, out.L);
    double AL[D * D];
    mat_mul<D, D>(A, out.L, AL);
    for (int k = 0; k < D * D; ++k) out.Q[k] = A[k] - AL[k];
}

// The one frequency of aligned kernels, mu = E v0, and A mu.
template <int D>
NOISEPAINT_INLINE void aligned_frequency(const Frequency<D>& fr, const double* A, double* mu, double* Amu) {
    for (int k = 0; k < D; ++k) {
        double acc = 0.0;
        for (int j = 0; j < 3; ++j) acc += fr.E[k * 3 + j] * fr.v0[j];
        mu[k] = acc;
    }
    for (int i = 0; i < D; ++i) {
        double acc = 0.0;
        for (int k = 0; k < D; ++k) acc += A[i * D + k] * mu[k];
        Amu[i] = acc;
    }
}

// What every set-up writes alike once its filter is known: the sample's grid, the envelope form,
// normal and flags, and the amplitude alpha. Aligned filtered kernels' further factor exp(-e/2)
// goes to the inner loop as e/2, added to the envelope's exponent: one add an impulse instead of
// a scalar exp at the end of the set-up's chain of dependent operations.
template <int D>
NOISEPAINT_INLINE void finish_setup(const GenSpec& spec, double cell, double inv_cell, int level,
                                    const Frequency<D>& fr, const double* Pinv, double alpha, bool filtered,
                                    double e_aligned, Prepared<D>& out) {
    Setup<D>& st = out.st;
    st.spec = spec;
    st.cell = cell;
    st.inv_cell = inv_cell;
    st.level = level;
    for (int k = 0; k < D * D; ++k) st.M[k] = static_cast<float>(2.0 * kPi * kPi * Pinv[k]);
    for (int k = 0; k < 3; ++k) st.n[k] = static_cast<float>(fr.n[k]);
    st.var = fr.var;
    st.project = fr.project;
    st.hasQ = filtered;
    out.zero = false;
    out.alpha = alpha;
    st.e_half = static_cast<float>(0.5 * e_aligned);
    out.amp = static_cast<float>(alpha);
}

// What the 3D inner loop needs of a plain var kernel (Setup::plain): LE = F0 I - QE / (F0 a).
NOISEPAINT_INLINE void set_plain(Setup<3>& st, const Frequency<3>& fr, double F0, double a) {
    st.plain = fr.var && fr.plain;
    st.f0 = static_cast<float>(F0);
    st.kappa = static_cast<float>(1.0 / (F0 * a));
}

// The footprint algebra of the 2D straight set-ups below, on named scalars: P = A + c F F^T,
// its inverse, the amplitude alpha, the support's half-extents (to st.ext) and inv_cell.

// A sample's filtered kernel in double (filtered_kernel). LE (before the factor F0) and QE serve
// kernels with per-impulse orientations (fr.var), m and e_aligned aligned ones.
template <int D>
struct FilteredKernel {
    Filter<D> flt;
    double LE[D * 3] = {}, QE[9] = {};
    double m[D] = {}, e_aligned = 0.0;
    double surviving = 1.0;   // computed when asked for, or when the footprint is very large
    bool zero = false;        // filtered to its mean: nothing worth summing
    bool normal_dependent = true;  // see Prepared
};

// The filtered kernel of a sample whose lobe has frequency precision A (and covariance SG = A^-1),
// frequency basis fr and cells of size `cell`, under footprint F (D x 2, or null).
template <int D>
inline void filtered_kernel(const Model& model, const GenSpec& spec, double cell, const double* A, const double* SG,
                            const double* F, const Frequency<D>& fr, bool want_var, FilteredKernel<D>& out) {
    const double sigma = model.p.filter_sigma;
    const double F0 = model.p.frequency;
    Filter<D>& flt = out.flt;
    double* LE = out.LE;
    double* QE = out.QE;
    double cells = 1.0;
    const double inv_cell = 1.0 / cell;
    // aligned kernels need only their one frequency mu = E v0 through the filter:
    // m = F0 L mu = F0 Pinv (A mu) and e = F0^2 mu^T Q mu = F0^2 (mu.(A mu) - (A mu).m / F0)
    double mu[D], Amu[D];
    double* mf = out.m;
    double& e_aligned = out.e_aligned;
    if (!fr.var) aligned_frequency<D>(fr, A, mu, Amu);
    // per-impulse orientations with an isotropic lobe (A = a I) and E = I (fr.plain): L = a P^-1
    // and Q = a I - a^2 P^-1, so the frequency maps need no products
    const bool plain_var = fr.var && fr.plain;
    const auto prepare = [&](double shrink) NOISEPAINT_INLINE_LAMBDA {
        if (fr.var && !plain_var)
            make_filter<D, true>(A, SG, F, sigma, shrink, flt);
        else
            make_filter<D, false>(A, SG, F, sigma, shrink, flt);
        cells = 1.0;
        for (int k = 0; k < D; ++k) {
            cells *= 2.0 * flt.ext[k] * inv_cell + 1.0;
        }
        if (!fr.var) {
            if (!flt.filtered) {
                for (int k = 0; k < D; ++k) mf[k] = F0 * mu[k];
                e_aligned = 0.0;
                return;
            }
            double e = 0.0;
            for (int i = 0; i < D; ++i) {
                double acc = 0.0;
                for (int k = 0; k < D; ++k) acc += flt.Pinv[i * D + k] * Amu[k];
                mf[i] = F0 * acc;
                e += Amu[i] * (mu[i] - acc);
            }
            e_aligned = F0 * F0 * std::max(e, 0.0);
            return;
        }
        if (!flt.filtered) {
            for (int k = 0; k < D * 3; ++k) LE[k] = fr.E[k];
            return;
        }
        if (plain_var) {
            const double a = A[0];
            for (int i = 0; i < D; ++i)
                for (int j = 0; j < D; ++j) {
                    LE[i * 3 + j] = a * flt.Pinv[i * D + j];
                    QE[i * 3 + j] = F0 * F0 * ((i == j ? a : 0.0) - a * a * flt.Pinv[i * D + j]);
                }
            if constexpr (D == 2) LE[2] = LE[5] = 0.0;  // uv directions have no third component
            return;
        }
        // frequency maps: m_i = F0 L E v_i, amplitude exp(-1/2 v^T (F0^2 E^T Q E) v)
        mat_mul<D, 3>(flt.L, fr.E, LE);
        double QEt[D * 3];
        mat_mul<D, 3>(flt.Q, fr.E, QEt);
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) {
                double sacc = 0.0;
                for (int k = 0; k < D; ++k) sacc += fr.E[k * 3 + i] * QEt[k * 3 + j];
                QE[i * 3 + j] = F0 * F0 * sacc;
            }
    };
    prepare(1.0);
    double surviving = 1.0;
    const double max_cells = D == 2 ? 1024.0 : 4096.0;
    // The quadrature over orientations costs dozens of exp: it decides what to do only when the
    // footprint is very large (alpha bounds it from above), and is otherwise computed only when
    // asked for, so that asking never changes a value.
    // What depends on the normal besides the sum's n: the unfiltered form's expansion (keyed by
    // the set-up's generation), the large-footprint decisions; the surviving variance of
    // projected kernels is recomputed from QE and alpha (finish_level).
    out.normal_dependent = !fr.project;
    if (flt.filtered && (cells > max_cells || flt.alpha < 1e-10)) {
        out.normal_dependent = true;
        surviving = surviving_variance<D>(flt.alpha, QE, e_aligned, fr, spec);
        // filtered to its mean: nothing left worth summing (std < 1e-5), or a footprint so
        // large that its support box would span too many cells while less than 1 % of the
        // standard deviation survives
        if (surviving < 1e-10 || (cells > max_cells && surviving < 1e-4)) {
            out.zero = true;
            out.surviving = surviving;
            return;
        }
        // otherwise bound the work by shrinking the filter (under-filtering) until it fits
        double shrink = 1.0;
        for (int attempt = 0; attempt < 40 && cells > max_cells; ++attempt) {
            shrink *= 0.5;
            prepare(shrink);
        }
        if (shrink < 1.0) surviving = surviving_variance<D>(flt.alpha, QE, e_aligned, fr, spec);
    } else if (flt.filtered && want_var) {
        surviving = surviving_variance<D>(flt.alpha, QE, e_aligned, fr, spec);
    }
    out.zero = false;
    out.surviving = surviving;
}

// filtered_kernel as the Setup of a sample: the generic set-up, which every sample the fast
// set-ups decline takes (unfiltered ones, zero, non-finite or huge footprints, lobes that are not
// isotropic outside uv with a Jacobian's special cases).
template <int D>
inline void prepare_reference(const Model& model, const GenSpec& spec, double cell, int level, const double* A,
                              const double* SG, const double* F, const Frequency<D>& fr, bool want_var,
                              Prepared<D>& out) {
    FilteredKernel<D> k;
    filtered_kernel<D>(model, spec, cell, A, SG, F, fr, want_var, k);
    out.normal_dependent = k.normal_dependent;
    if (k.zero) {
        out.zero = true;
        out.surviving = static_cast<float>(k.surviving);
        return;
    }
    const double F0 = model.p.frequency;
    const double inv_cell = 1.0 / cell;
    Setup<D>& st = out.st;
    for (int j = 0; j < D; ++j) st.ext[j] = k.flt.ext[j];
    out.surviving = static_cast<float>(k.surviving);
    for (int j = 0; j < 9; ++j) out.QE[j] = k.QE[j];
    if constexpr (D == 3) st.r2 = support_r2<3>(k.flt.P, inv_cell);
    if (fr.var) {
        for (int j = 0; j < D * 3; ++j) st.LE[j] = static_cast<float>(F0 * k.LE[j]);
        for (int j = 0; j < 9; ++j) st.QE[j] = static_cast<float>(k.QE[j]);
    } else {
        for (int j = 0; j < D; ++j) st.m[j] = static_cast<float>(k.m[j]);
    }
    finish_setup<D>(spec, cell, inv_cell, level, fr, k.flt.Pinv, k.flt.alpha, k.flt.filtered, k.e_aligned, out);
    if constexpr (D == 3) set_plain(st, fr, F0, A[0]);
}

}  // namespace noisepaint::gabor

// noisepaint/gabor/surviving.h — the fraction of the noise's variance a filter lets through.
//
//   surviving_variance<D>(alpha, QE, e, fr, spec)   for a filtered kernel of amplitude alpha:
//       alpha exp(-e) for aligned kernels; for per-impulse orientations alpha E_v[exp(-v^T QE v)]
//       over the orientation distribution: closed form (Bessel I0) where it is uniform in a plane,
//       quadrature otherwise
//   projected_surviving<D>(QE, alpha, n)            orientations uniform in the tangent plane of n
//
// With random phases the variance of the noise is the sum of its kernels' squared amplitudes:
// filtering scales a kernel's by alpha^2 exp(-mu^T Q mu) and its envelope's integral by
// 1 / alpha (wider by the same factor), so the fraction left is alpha exp(-mu^T Q mu). What is
// lost is what a colour map must be blurred by (Lagae et al. 2009, colour-map filtering).
// ------------------------------------------------------------------------------------------
#pragma once
#include <algorithm>
#include <cmath>

#include "kernel.h"

namespace noisepaint::gabor {

template <int D>
inline double quad_form3(const double* QE, const double* v) {
    double e = 0.0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) e += v[i] * QE[i * 3 + j] * v[j];
    return e;
}

// exp(-x) I0(x) for x >= 0 (Abramowitz & Stegun 9.8.1-9.8.2, relative error below 2e-7).
inline double bessel_i0e(double x) {
    if (x < 3.75) {
        const double t = (x / 3.75) * (x / 3.75);
        return std::exp(-x) *
               (1.0 + t * (3.5156229 + t * (3.0899424 + t * (1.2067492 + t * (0.2659732 + t * (0.0360768 + t * 0.0045813))))));
    }
    const double u = 3.75 / x;
    return (0.39894228 + u * (0.01328592 + u * (0.00225319 + u * (-0.00157565 + u * (0.00916281 + u * (-0.02057706 +
            u * (0.02635537 + u * (-0.01647633 + u * 0.00392377)))))))) / std::sqrt(x);
}

// Orientations uniform in a plane (t, b): with v = cos(w) t + sin(w) b,
// v^T QE v = m + r cos(2w - phi), and the average over w of alpha exp(-m - r cos(...)) is
// alpha exp(-m) I0(r) — the Bessel term of the filtered variance, exact.
template <int D>
inline double planar_surviving(const double* QE, double alpha, const double* t, const double* b) {
    const double qtt = quad_form3<D>(QE, t), qbb = quad_form3<D>(QE, b);
    double qtb = 0.0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) qtb += 0.5 * (t[i] * b[j] + b[i] * t[j]) * QE[i * 3 + j];
    const double m = 0.5 * (qtt + qbb);
    const double r = std::sqrt(0.25 * (qtt - qbb) * (qtt - qbb) + qtb * qtb);
    return alpha * std::exp(r - m) * bessel_i0e(r);
}

// The same for directions uniform in the tangent plane of the unit normal n (any frame will do).
template <int D>
inline double projected_surviving(const double* QE, double alpha, const double* nn) {
    double t[3] = {1, 0, 0};
    if (std::fabs(nn[0]) > 0.9) { t[0] = 0; t[1] = 1; }
    double d = t[0] * nn[0] + t[1] * nn[1] + t[2] * nn[2];
    for (int k = 0; k < 3; ++k) t[k] -= d * nn[k];
    d = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    for (int k = 0; k < 3; ++k) t[k] /= d;
    const double b[3] = {nn[1] * t[2] - nn[2] * t[1], nn[2] * t[0] - nn[0] * t[2], nn[0] * t[1] - nn[1] * t[0]};
    return planar_surviving<D>(QE, alpha, t, b);
}

// Fraction of variance surviving the filter of a filtered kernel of amplitude alpha:
// alpha * E_v[exp(-mu^T Q mu)], exact for aligned kernels (e_aligned = v0^T QE v0, which they
// keep instead of QE) and for orientations uniform in a plane, by quadrature over the
// orientation distribution otherwise.
template <int D>
inline double surviving_variance(double alpha, const double* QE, double e_aligned, const Frequency<D>& fr,
                                 const GenSpec& spec) {
    if (!fr.var) return alpha * std::exp(-e_aligned);
    double acc = 0.0;
    int count = 0;
    if (fr.project) return projected_surviving<D>(QE, alpha, fr.n);
    if (spec.kind == Kind::Angle && spec.iso >= 1.0) {  // the whole half circle: uniform in the plane
        const double t[3] = {1, 0, 0}, b[3] = {0, 1, 0};
        return planar_surviving<D>(QE, alpha, t, b);
    }
    if (spec.kind == Kind::Angle) {
        const int K = 32;
        for (int k = 0; k < K; ++k) {
            const double y = spec.iso * (2.0 * (k + 0.5) / K - 1.0) * 0.25;
            const double v[3] = {std::cos(2 * kPi * y), std::sin(2 * kPi * y), 0.0};
            acc += std::exp(-quad_form3<D>(QE, v));
            ++count;
        }
    } else {  // Fibonacci points on the cap
        const int K = 64;
        for (int k = 0; k < K; ++k) {
            const double ct = 1.0 - spec.iso * (k + 0.5) / K;
            const double stt = std::sqrt(std::max(0.0, 1.0 - ct * ct));
            const double ph = 2.399963229728653 * k;
            double v[3];
            for (int c = 0; c < 3; ++c)
                v[c] = ct * spec.axis[c] + stt * (std::cos(ph) * spec.perp1[c] + std::sin(ph) * spec.perp2[c]);
            acc += std::exp(-quad_form3<D>(QE, v));
            ++count;
        }
    }
    return alpha * acc / count;
}

}  // namespace noisepaint::gabor

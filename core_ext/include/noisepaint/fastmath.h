// noisepaint/fastmath.h — branch-free polynomial kernels that vectorise.
//
//   window_envelope(q)  exp(-q) * taper(q): the Gaussian envelope, untouched while it is above 5 %
//                       of its peak (q < ln 20), then tapered by a cubic smoothstep to exactly
//                       zero at 1 % (q = ln 100). C1 everywhere, so bump maps show no crease; the
//                       taper moves the half-maximum bandwidth by < 5 % (a Hann window over the
//                       whole support would widen it by 29 %, a hard cut at 5 % by 7.5 %).
//                       Relative error < 1e-6; exactly zero from q = ln 100 on.
//   cos2pi(t)           cos(2 pi t) for any finite t. Absolute error < 6e-7.
//   exp2_neg(x)         2^x for x <= 0 (clamped at -126). Relative error < 4e-7.
//   split_log2(x, &t)   for a positive normal double x: k = floor(log2 x), t = log2 x - k in
//                       [0, 1), in double (error of t < 1e-13; t = 0 exactly at powers of 2).
//   quarter_sincos(t)   cos and sin of (pi / 2) t for t in [0, 1], in double (error < 1e-13;
//                       exactly 1 and 0 at t = 0).
//   pow2i(n)            2^n exactly, for integers n in [-1022, 1023].
// All are forced inline: called out of line inside a loop, they stop it vectorising.
//
// Polynomial coefficients were fitted in Chebyshev form on the reduced range, then converted.
// ------------------------------------------------------------------------------------------
#pragma once
#include <cmath>
#include <cstdint>
#include <cstring>

#if defined(__GNUC__) || defined(__clang__)
#define NOISEPAINT_INLINE inline __attribute__((always_inline))
#define NOISEPAINT_INLINE_LAMBDA __attribute__((always_inline))
#else
#define NOISEPAINT_INLINE inline
#define NOISEPAINT_INLINE_LAMBDA
#endif

namespace noisepaint {

constexpr double kQTaper = 2.995732273553991;  // ln 20: the taper starts at 5 % of the peak
constexpr double kQMax = 4.605170185988092;    // ln 100: the support ends at 1 %
constexpr float kQTaperF = 2.995732273553991f;
constexpr float kQMaxF = 4.605170185988092f;

NOISEPAINT_INLINE float cos2pi(float t) {
    const float y = t - std::nearbyint(t);  // y in [-1/2, 1/2]
    const float z = y * y;
    float r = 6.575594902e+00f;  // degree 6 in z: float rounding already dominates the error
    r = r * z - 2.600051689e+01f;
    r = r * z + 6.017622757e+01f;
    r = r * z - 8.545116425e+01f;
    r = r * z + 6.493917084e+01f;
    r = r * z - 1.973920631e+01f;
    r = r * z + 1.0f;
    return r;
}

NOISEPAINT_INLINE float exp2_neg(float x) {
    x = x < -126.0f ? -126.0f : x;
    const float n = std::nearbyint(x);
    const float f = x - n;  // [-1/2, 1/2]
    float p = 1.339528593e-03f;  // degree 5 on [-1/2, 1/2]
    p = p * f + 9.670767933e-03f;
    p = p * f + 5.550340563e-02f;
    p = p * f + 2.402221113e-01f;
    p = p * f + 6.931471825e-01f;
    p = p * f + 1.0f;
    const int32_t bits = (static_cast<int32_t>(n) + 127) << 23;
    float scale;
    std::memcpy(&scale, &bits, sizeof scale);
    return p * scale;
}

// The double-precision helpers of uv with a Jacobian (eval_uv): per sample they replace libm's
// log2, sincos and exp2, which had cost ~5 % of such a sample.
NOISEPAINT_INLINE double pow2i(int n) {
    const uint64_t bits = static_cast<uint64_t>(n + 1023) << 52;
    double r;
    std::memcpy(&r, &bits, sizeof r);
    return r;
}

NOISEPAINT_INLINE int split_log2(double x, double* t) {
    uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    int e = static_cast<int>((bits >> 52) & 0x7ff) - 1023;
    bits = (bits & 0x000fffffffffffffULL) | 0x3ff0000000000000ULL;  // mantissa m in [1, 2)
    double m;
    std::memcpy(&m, &bits, sizeof m);
    if (m > 1.4142135623730951) {  // m in [sqrt 1/2, sqrt 2): |s| < 0.172 below
        m *= 0.5;
        ++e;
    }
    // log2 m = (2 / ln 2) atanh(s), s = (m - 1) / (m + 1): the odd series to s^15 (the next
    // term is below 4e-15)
    const double sv = (m - 1.0) / (m + 1.0), z = sv * sv;
    double r = 1.0 / 15.0;
    r = r * z + 1.0 / 13.0;
    r = r * z + 1.0 / 11.0;
    r = r * z + 1.0 / 9.0;
    r = r * z + 1.0 / 7.0;
    r = r * z + 1.0 / 5.0;
    r = r * z + 1.0 / 3.0;
    r = r * z + 1.0;
    const double l = 2.8853900817779268 * sv * r;  // in [-1/2, 1/2]; 0 exactly at m = 1
    if (l < 0.0) {
        *t = l + 1.0;
        return e - 1;
    }
    *t = l;
    return e;
}

NOISEPAINT_INLINE void quarter_sincos(double t, double* c, double* s) {
    const double x = 1.5707963267948966 * t, z = x * x;  // Taylor to x^18 and x^17 on [0, pi/2]
    double cr = -1.0 / 6402373705728000.0;  // -1/18!
    cr = cr * z + 1.0 / 20922789888000.0;
    cr = cr * z - 1.0 / 87178291200.0;
    cr = cr * z + 1.0 / 479001600.0;
    cr = cr * z - 1.0 / 3628800.0;
    cr = cr * z + 1.0 / 40320.0;
    cr = cr * z - 1.0 / 720.0;
    cr = cr * z + 1.0 / 24.0;
    cr = cr * z - 0.5;
    *c = cr * z + 1.0;
    double sr = 1.0 / 355687428096000.0;  // 1/17!
    sr = sr * z - 1.0 / 1307674368000.0;
    sr = sr * z + 1.0 / 6227020800.0;
    sr = sr * z - 1.0 / 39916800.0;
    sr = sr * z + 1.0 / 362880.0;
    sr = sr * z - 1.0 / 5040.0;
    sr = sr * z + 1.0 / 120.0;
    sr = sr * z - 1.0 / 6.0;
    *s = (sr * z + 1.0) * x;
}

// The taper of the envelope at q: 1 up to 5 % of the peak, 0 from 1 %, a smoothstep between
// (C1 at both ends).
NOISEPAINT_INLINE float window_taper(float q) {
    float t = (q - kQTaperF) * (1.0f / (kQMaxF - kQTaperF));
    t = t < 0.0f ? 0.0f : (t > 1.0f ? 1.0f : t);
    return 1.0f - t * t * (3.0f - 2.0f * t);
}

NOISEPAINT_INLINE float window_envelope(float q) { return exp2_neg(-1.4426950408889634f * q) * window_taper(q); }

// window_envelope(q) * exp(-extra), with one exp: the taper depends on q alone.
NOISEPAINT_INLINE float window_envelope_exp(float q, float extra) {
    return exp2_neg(-1.4426950408889634f * (q + extra)) * window_taper(q);
}

}  // namespace noisepaint

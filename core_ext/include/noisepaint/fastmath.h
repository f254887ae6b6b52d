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

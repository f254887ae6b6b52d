// noisepaint/anisotropic.h — anisotropic noise (Goldberg, Zwicker and Durand 2008) at a sample.
//
//   anisotropic_sample(spec, uv, J, F, &value, &surviving)
//
// The sub-band tiles are made in Python (noise/anisotropic.py, by FFT) and passed with the
// sectors innermost (octaves, n, n, sectors); this is the per-sample
// sum AnisotropicNoise.uv_reference writes in NumPy: for octave s and sector o the sub-band's
// uv frequency ν (octave F0 2^(s − 2 + shift), the shift the whole octaves of sqrt|det J|),
// its weight w² the target power at the surface frequency J^-T ν, faded by the footprint
// (clip(2 − 4 |F^T ν| · 2 · filter_width, 0, 1)²), and the tile read bilinearly at uv in its
// octave's texels. value = Σ w T / sqrt(Σ w² before the fade); surviving = after / before.
// ------------------------------------------------------------------------------------------
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>

namespace noisepaint::anisotropic {

struct Spec {
    const float* tiles;   // (octaves, n, n, sectors), row-major: tiles[s][y][x][o], so that one
                          // texel's sectors share a cache line
    int octaves, sectors;
    int64_t n;
    double frequency;     // F0, cycles per uv unit (per surface unit with J)
    double log2_sd;       // the target's standard deviation in log2 |f|: bandwidth / 2.3548
    double orientation;   // radians
    double spread;        // the target's full-weight half-angle: max(isotropy π/2, π / (2 sectors))
    double f_band;        // a tile's band middle, cycles per texel
    double filter_width;
};

constexpr double kPi = 3.14159265358979323846;

// The target's angular factor at a frequency of angle `angle` (as _target_power): 1 within the
// spread of the orientation (mod π), a Gaussian in half-sectors beyond it.
inline double angular_power(const Spec& s, double angle) {
    double a = std::fmod(angle - s.orientation + 0.5 * kPi, kPi);
    if (a < 0) a += kPi;
    a = std::fabs(a - 0.5 * kPi);
    const double beyond = (a - s.spread) / (0.5 * kPi / s.sectors);
    return a <= s.spread ? 1.0 : std::exp(-0.5 * beyond * beyond);
}

constexpr int kMaxSectors = 64;

// A sub-band's surface frequency is J^-T ν = f_s J^-T e_o (e_o the sector's unit vector): its
// angle and log2 |J^-T e_o| are the sector's for every octave, so the target's angular factor
// and the radial Gaussian's offset are found once per sector; likewise |F^T e_o| for the fade.
inline void anisotropic_sample(const Spec& s, const double* uv, const double* J, const double* F, double* value,
                               double* surviving) {
    int shift = 0;
    double Jit[4] = {1, 0, 0, 1};  // J^-T, row-major
    if (J) {
        const double det = J[0] * J[3] - J[1] * J[2];
        const double scale = std::log2(std::sqrt(std::fabs(det)));
        if (std::isfinite(scale)) shift = static_cast<int>(std::clamp(std::nearbyint(scale), -40.0, 40.0));
        // inv(J) = [[J3, -J1], [-J2, J0]] / det; its transpose
        Jit[0] = J[3] / det, Jit[1] = -J[2] / det, Jit[2] = -J[1] / det, Jit[3] = J[0] / det;
    }
    double log_len[kMaxSectors], ang_w[kMaxSectors], per_pixel[kMaxSectors];
    for (int o = 0; o < s.sectors; ++o) {
        const double ang = o * kPi / s.sectors, ex = std::cos(ang), ey = std::sin(ang);
        const double sx = Jit[0] * ex + Jit[1] * ey, sy = Jit[2] * ex + Jit[3] * ey;  // on the surface
        log_len[o] = 0.5 * std::log2(std::max(sx * sx + sy * sy, 1e-300));
        ang_w[o] = angular_power(s, std::atan2(sy, sx));
        per_pixel[o] = F ? std::hypot(F[0] * ex + F[2] * ey, F[1] * ex + F[3] * ey) : 0.0;  // |F^T e_o|
    }
    const bool finite = std::isfinite(uv[0]) && std::isfinite(uv[1]);
    double before = 0.0, after = 0.0, acc = 0.0;
    for (int o_s = 0; o_s < s.octaves; ++o_s) {
        const int m = o_s - 2 + shift;
        const double f_s = s.frequency * std::exp2(m);
        int64_t x0 = 0, y0 = 0, x1 = 0, y1 = 0;
        double fx = 0, fy = 0;
        if (finite) {
            const double tx = uv[0] * (f_s / s.f_band), ty = uv[1] * (f_s / s.f_band);
            const double flx = std::floor(tx), fly = std::floor(ty);
            fx = tx - flx, fy = ty - fly;
            const auto wrap = [&](int64_t i) { i %= s.n; return i < 0 ? i + s.n : i; };
            x0 = wrap(static_cast<int64_t>(flx)), y0 = wrap(static_cast<int64_t>(fly));
            x1 = wrap(x0 + 1), y1 = wrap(y0 + 1);
        }
        const int tile = ((m % s.octaves) + s.octaves) % s.octaves;
        for (int o = 0; o < s.sectors; ++o) {
            const double l = (m + log_len[o]) / s.log2_sd;  // log2(|J^-T ν| / F0) in standard deviations
            double w2 = std::exp(-0.5 * l * l) * ang_w[o];
            before += w2;
            if (F) {
                const double fade = std::clamp(2.0 - 4.0 * f_s * per_pixel[o] * 2.0 * s.filter_width, 0.0, 1.0);
                w2 *= fade * fade;
            }
            after += w2;
            if (finite) {
                const float* t = s.tiles + static_cast<int64_t>(tile) * s.n * s.n * s.sectors + o;
                const int64_t c = s.sectors;
                const double band = (1 - fx) * (1 - fy) * t[(y0 * s.n + x0) * c] +
                                    fx * (1 - fy) * t[(y0 * s.n + x1) * c] +
                                    (1 - fx) * fy * t[(y1 * s.n + x0) * c] + fx * fy * t[(y1 * s.n + x1) * c];
                acc += std::sqrt(w2) * band;
            }
        }
    }
    *value = finite ? acc / std::sqrt(std::max(before, 1e-300)) : NAN;
    *surviving = after / std::max(before, 1e-300);
}

}  // namespace noisepaint::anisotropic

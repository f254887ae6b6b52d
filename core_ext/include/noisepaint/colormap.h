// noisepaint/colormap.h — the variance-filtered colour-map lookup, one value at a time.
//
// The readable version is noisepaint.colormaps.apply_reference (NumPy); this is the same
// arithmetic for the bake's and the preview's images: the table holds the colour map blurred in
// linear light by sigma = sqrt(1 - surviving variance), sampled on (sigma, value) grids; a value
// is looked up bilinearly, then encoded to sRGB.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

namespace noisepaint::colormap {

struct Table {
    const double* rgb;   // (n_sigma, n_value, 3), linear light
    size_t n_sigma, n_value;
    double span;         // values cover [-span, span]
};

inline float linear_to_srgb(double c) {
    c = std::min(1.0, std::max(0.0, c));
    return static_cast<float>(c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055);
}

// value v with surviving variance fraction s (1: nothing lost) -> sRGB out[0..2].
inline void lookup(const Table& t, double v, double s, float* out) {
    if (std::isnan(v)) {
        out[0] = out[1] = out[2] = std::numeric_limits<float>::quiet_NaN();
        return;
    }
    const double x = (std::min(t.span, std::max(-t.span, v)) + t.span) / (2 * t.span) * double(t.n_value - 1);
    double y = std::sqrt(std::min(1.0, std::max(0.0, 1.0 - s))) * double(t.n_sigma - 1);
    if (!std::isfinite(y)) y = 0.0;
    const size_t x0 = std::min(static_cast<size_t>(x), t.n_value - 2);
    const size_t y0 = std::min(static_cast<size_t>(y), t.n_sigma - 2);
    const double fx = x - double(x0), fy = y - double(y0);
    const double* a = t.rgb + 3 * (y0 * t.n_value + x0);  // (y0, x0); (y0, x0 + 1) follows it
    const double* b = a + 3 * t.n_value;                   // (y0 + 1, x0)
    for (int c = 0; c < 3; ++c) {
        const double lin = (1 - fy) * ((1 - fx) * a[c] + fx * a[3 + c]) + fy * ((1 - fx) * b[c] + fx * b[3 + c]);
        out[c] = linear_to_srgb(lin);
    }
}

}  // namespace noisepaint::colormap

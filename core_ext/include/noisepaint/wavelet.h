// noisepaint/wavelet.h — reading wavelet noise's tile (Cook and DeRose 2005).
//
//   wavelet_read<D>(tile, n, x)      Σ t_i N(x − i) over the 3^D coefficients around x (cells)
//   wavelet_projected(tile, n, x, u, steps, weights, m)
//                                    Σ_s w_s · wavelet_read<3>(x + steps_s u): the 3D noise
//                                    integrated along the unit normal u
//
// The tile (n^D float32, row-major, periodic) is made in Python (noise/wavelet.py: the white
// coefficients minus their projection onto the coarse B-splines, by FFT); this is its quadratic
// B-spline reconstruction, the same sum as WaveletNoise._read_reference: the cells floor(x) − 2,
// − 1 and − 0 along each axis, weighted (1 − f)²/2, (−2f² + 2f + 1)/2 and f²/2 for f = x − floor(x).
// ------------------------------------------------------------------------------------------
#pragma once
#include <cmath>
#include <cstdint>

namespace noisepaint::wavelet {

template <int D>
inline double wavelet_read(const float* tile, int64_t n, const double* x) {
    double w[3][3];
    int64_t idx[3][3];
    for (int a = 0; a < D; ++a) {
        const double fl = std::floor(x[a]), f = x[a] - fl;
        w[a][0] = 0.5 * (1.0 - f) * (1.0 - f);
        w[a][1] = 0.5 * (-2.0 * f * f + 2.0 * f + 1.0);
        w[a][2] = 0.5 * f * f;
        const int64_t base = static_cast<int64_t>(fl) - 2;
        for (int o = 0; o < 3; ++o) {
            const int64_t i = (base + o) % n;
            idx[a][o] = i < 0 ? i + n : i;
        }
    }
    double out = 0.0;
    if constexpr (D == 2) {
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) out += w[0][i] * w[1][j] * tile[idx[0][i] * n + idx[1][j]];
    } else {
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) {
                const double wij = w[0][i] * w[1][j];
                const float* row = tile + (idx[0][i] * n + idx[1][j]) * n;
                for (int k = 0; k < 3; ++k) out += wij * w[2][k] * row[idx[2][k]];
            }
    }
    return out;
}

inline double wavelet_projected(const float* tile, int64_t n, const double* x, const double* u, const double* steps,
                                const double* weights, int m) {
    double total = 0.0;
    for (int s = 0; s < m; ++s) {
        const double p[3] = {x[0] + steps[s] * u[0], x[1] + steps[s] * u[1], x[2] + steps[s] * u[2]};
        total += weights[s] * wavelet_read<3>(tile, n, p);
    }
    return total;
}

}  // namespace noisepaint::wavelet

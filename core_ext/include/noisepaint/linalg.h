// noisepaint/linalg.h — tiny fixed-size symmetric matrix helpers (row-major double).
//
//   inverse_sym<D>(P, out) -> det   inverse of a symmetric D x D matrix (D = 2 or 3)
//   mat_mul<D, N>(A, B, out)        out = A (D x D) * B (D x N)
// ------------------------------------------------------------------------------------------
#pragma once

#include "fastmath.h"  // NOISEPAINT_INLINE

namespace noisepaint {

template <int D>
inline double inverse_sym(const double* P, double* out);

template <>
NOISEPAINT_INLINE double inverse_sym<2>(const double* P, double* out) {
    const double det = P[0] * P[3] - P[1] * P[2];
    const double inv = 1.0 / det;
    out[0] = P[3] * inv;
    out[1] = -P[1] * inv;
    out[2] = -P[2] * inv;
    out[3] = P[0] * inv;
    return det;
}

template <>
NOISEPAINT_INLINE double inverse_sym<3>(const double* m, double* out) {
    const double c00 = m[4] * m[8] - m[5] * m[7];
    const double c01 = m[5] * m[6] - m[3] * m[8];
    const double c02 = m[3] * m[7] - m[4] * m[6];
    const double det = m[0] * c00 + m[1] * c01 + m[2] * c02;
    const double inv = 1.0 / det;
    out[0] = c00 * inv;
    out[1] = (m[2] * m[7] - m[1] * m[8]) * inv;
    out[2] = (m[1] * m[5] - m[2] * m[4]) * inv;
    out[3] = c01 * inv;
    out[4] = (m[0] * m[8] - m[2] * m[6]) * inv;
    out[5] = (m[2] * m[3] - m[0] * m[5]) * inv;
    out[6] = c02 * inv;
    out[7] = (m[1] * m[6] - m[0] * m[7]) * inv;
    out[8] = (m[0] * m[4] - m[1] * m[3]) * inv;
    return det;
}

template <int D, int N>
NOISEPAINT_INLINE void mat_mul(const double* A, const double* B, double* out) {
    for (int i = 0; i < D; ++i)
        for (int j = 0; j < N; ++j) {
            double s = 0.0;
            for (int k = 0; k < D; ++k) s += A[i * D + k] * B[k * N + j];
            out[i * N + j] = s;
        }
}

}  // namespace noisepaint

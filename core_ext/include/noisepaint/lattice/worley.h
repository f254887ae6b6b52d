// noisepaint/lattice/worley.h — Worley's cellular noise F1 (Worley 1996), 2D and 3D.
//
//   worley3(x, seed_k) / worley2(x, seed_k)   the distance from x to the nearest feature point,
//                                             in lattice units
//   worley_block<D>(x, seed_k, &exact)        the same within the 3^d block (branch-free), and
//                                             whether that is the nearest of all
//   worley_block_lanes<D>(x, seed_k, d, exact) the same for 8 points at once (vectorised)
//
// One feature point per lattice cell, uniform within it. The nearest lies in the 3^d cells around
// x's unless it is farther than x is from that block's faces (1 + the least fraction to a face
// of x's cell); then the 5^d block is searched too, so the distance is exact and continuous.
// Not band-pass, not Gaussian (a distance is >= 0 and skewed), and not filterable: fractal sums
// fade its octaves by frequency clamping.
// ------------------------------------------------------------------------------------------
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "lattice.h"

namespace noisepaint::lattice {

// The squared distance from x (fractions f in its cell c) to the feature point of cell c + off.
template <int D>
inline double feature_d2(const int64_t* c, const int* off, const double* f, uint64_t seed_k) {
    uint32_t h = lattice_hash(c[0] + off[0], c[1] + off[1], D == 3 ? c[2] + off[2] : 0, Family::Worley, seed_k);
    double d2 = 0.0;
    for (int a = 0; a < D; ++a) {
        h = hash32(h + static_cast<uint32_t>(a) * 0x9e3779b9U);
        const double p = off[a] + static_cast<double>(h) * (1.0 / 4294967296.0);  // from x's cell
        d2 += (p - f[a]) * (p - f[a]);
    }
    return d2;
}

// x's cell c, its fractions f, and the least distance from x to the faces of the 3^d block.
template <int D>
inline double worley_cell(const double* x, int64_t* c, double* f) {
    double margin = 1.0;
    for (int a = 0; a < D; ++a) {
        const double fl = std::floor(x[a]);
        c[a] = static_cast<int64_t>(fl);
        f[a] = x[a] - fl;
        margin = std::min(margin, std::min(f[a], 1.0 - f[a]));
    }
    return 1.0 + margin;
}

// The nearest feature point's distance within the 3^d block around x's cell; *exact: whether
// it is the nearest of all (no point outside the block can be nearer). Branch-free, for loops
// over points that the compiler vectorises.
template <int D>
inline double worley_block(const double* x, uint64_t seed_k, bool* exact) {
    int64_t c[3] = {0, 0, 0};
    double f[3] = {0, 0, 0};
    const double reach = worley_cell<D>(x, c, f);
    double best = INFINITY;
    for (int i = -1; i <= 1; ++i)
        for (int j = -1; j <= 1; ++j)
            for (int k = D == 3 ? -1 : 0; k <= (D == 3 ? 1 : 0); ++k) {
                const int off[3] = {i, j, k};
                best = std::min(best, feature_d2<D>(c, off, f, seed_k));
            }
    const double d = std::sqrt(best);
    *exact = d <= reach;
    return d;
}

template <int D>
inline double worley(const double* x, uint64_t seed_k) {
    bool exact;
    const double d = worley_block<D>(x, seed_k, &exact);
    if (exact) return d;
    int64_t c[3] = {0, 0, 0};
    double f[3] = {0, 0, 0};
    worley_cell<D>(x, c, f);
    double best = d * d;  // and the shell of the 5^d block
    for (int i = -2; i <= 2; ++i)
        for (int j = -2; j <= 2; ++j)
            for (int k = D == 3 ? -2 : 0; k <= (D == 3 ? 2 : 0); ++k) {
                if (std::max(std::abs(i), std::max(std::abs(j), std::abs(k))) < 2) continue;
                const int off[3] = {i, j, k};
                best = std::min(best, feature_d2<D>(c, off, f, seed_k));
            }
    return std::sqrt(best);
}

// worley_block for kLanes points at once (x: kLanes rows of D), each step a loop over the lanes
// that the compiler vectorises: the same values as worley_block point by point.
constexpr int kLanes = 8;

template <int D>
inline void worley_block_lanes(const double* x, uint64_t seed_k, double* d, bool* exact) {
    int64_t c[3][kLanes] = {};
    double f[3][kLanes] = {}, reach[kLanes], best[kLanes];
    for (int l = 0; l < kLanes; ++l) reach[l] = 1.0, best[l] = INFINITY;
    for (int a = 0; a < D; ++a)
        for (int l = 0; l < kLanes; ++l) {
            const double fl = std::floor(x[D * l + a]);
            c[a][l] = static_cast<int64_t>(fl);
            f[a][l] = x[D * l + a] - fl;
            reach[l] = std::min(reach[l], std::min(f[a][l], 1.0 - f[a][l]));
        }
    for (int i = -1; i <= 1; ++i)
        for (int j = -1; j <= 1; ++j)
            for (int k = D == 3 ? -1 : 0; k <= (D == 3 ? 1 : 0); ++k) {
                const int off[3] = {i, j, k};
                for (int l = 0; l < kLanes; ++l) {
                    uint32_t h = lattice_hash(c[0][l] + i, c[1][l] + j, D == 3 ? c[2][l] + k : 0, Family::Worley,
                                              seed_k);
                    double d2 = 0.0;
                    for (int a = 0; a < D; ++a) {
                        h = hash32(h + static_cast<uint32_t>(a) * 0x9e3779b9U);
                        const double p = off[a] + static_cast<double>(h) * (1.0 / 4294967296.0);
                        d2 += (p - f[a][l]) * (p - f[a][l]);
                    }
                    best[l] = std::min(best[l], d2);
                }
            }
    for (int l = 0; l < kLanes; ++l) {
        d[l] = std::sqrt(best[l]);
        exact[l] = d[l] <= 1.0 + reach[l];
    }
}

inline double worley3(const double* x, uint64_t seed_k) { return worley<3>(x, seed_k); }
inline double worley2(const double* x, uint64_t seed_k) { return worley<2>(x, seed_k); }

}  // namespace noisepaint::lattice

// The minimum and maximum of a 3D grid over (2r + 1)^3 windows clamped at the border: the bounds
// a varying field keeps beside its voxels (paramfields.VoxelGrid; scipy's minimum_filter and
// maximum_filter with mode "nearest" are the readable reference the tests compare with).
//
// A box window is separable: the extreme over the box is the extreme along axis 0 of the extreme
// along axis 1 of the extreme along axis 2. Along one axis, van Herk and Gil-Werman's scheme costs
// three comparisons an element whatever r: pad the line with copies of its end values (which a
// clamped window's extreme does not notice), cut it into blocks of w = 2r + 1, and keep each
// element's running extreme from its block's start (ahead) and to its block's end (behind). Any
// w consecutive elements span at most two blocks, so the window starting at i has the extreme of
// behind[i] and ahead[i + w - 1].
#pragma once
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace noisepaint::dilate {

// The contiguous axis: lines of n, one at a time, scalar (the same scheme as along()).
inline void along_lines(float* lo, float* hi, int64_t lines, int64_t n, int64_t r) {
    if (r <= 0 || n <= 1) return;
    r = std::min(r, n - 1);
    const int64_t w = 2 * r + 1, m = n + 2 * r;
    std::vector<float> pl(m), ph(m), al(m), ah(m), bl(m), bh(m);
    for (int64_t o = 0; o < lines; ++o) {
        float* L = lo + o * n;
        float* H = hi + o * n;
        // the padded line: r copies of each end value around it
        std::fill(pl.begin(), pl.begin() + r, L[0]);
        std::fill(ph.begin(), ph.begin() + r, H[0]);
        std::copy(L, L + n, pl.begin() + r);
        std::copy(H, H + n, ph.begin() + r);
        std::fill(pl.begin() + r + n, pl.end(), L[n - 1]);
        std::fill(ph.begin() + r + n, ph.end(), H[n - 1]);
        for (int64_t b = 0; b < m; b += w) {
            const int64_t e = std::min(b + w, m);
            al[b] = pl[b], ah[b] = ph[b];
            for (int64_t j = b + 1; j < e; ++j) al[j] = std::min(al[j - 1], pl[j]), ah[j] = std::max(ah[j - 1], ph[j]);
            bl[e - 1] = pl[e - 1], bh[e - 1] = ph[e - 1];
            for (int64_t j = e - 2; j >= b; --j) bl[j] = std::min(bl[j + 1], pl[j]), bh[j] = std::max(bh[j + 1], ph[j]);
        }
        for (int64_t i = 0; i < n; ++i) L[i] = std::min(bl[i], al[i + w - 1]), H[i] = std::max(bh[i], ah[i + w - 1]);
    }
}

// One axis: `lo` and `hi` (outer, n, inner), inner contiguous, filtered along n in place. Up to
// `chunk` inner columns are done together, so the loops vectorise over them and the running
// extremes stay in cache.
inline void along(float* lo, float* hi, int64_t outer, int64_t n, int64_t inner, int64_t r) {
    if (r <= 0 || n <= 1) return;
    r = std::min(r, n - 1);  // wider windows hold the whole line anyway
    const int64_t w = 2 * r + 1, m = n + 2 * r, chunk = std::min<int64_t>(inner, 64);
    std::vector<float> ahead_lo(m * chunk), ahead_hi(m * chunk), behind_lo(m * chunk), behind_hi(m * chunk);
    auto row = [&](int64_t j) { return std::min(std::max(j - r, int64_t(0)), n - 1) * inner; };
    for (int64_t o = 0; o < outer; ++o)
        for (int64_t k0 = 0; k0 < inner; k0 += chunk) {
            const int64_t c = std::min(chunk, inner - k0);
            float* L = lo + o * n * inner + k0;
            float* H = hi + o * n * inner + k0;
            // the running extremes over padded rows first..last (step +1: ahead, -1: behind)
            auto running = [&](int64_t first, int64_t last, int64_t step, float* run_lo, float* run_hi) {
                std::copy(L + row(first), L + row(first) + c, run_lo + first * chunk);
                std::copy(H + row(first), H + row(first) + c, run_hi + first * chunk);
                for (int64_t j = first + step; j != last + step; j += step) {
                    const float* l = L + row(j);
                    const float* h = H + row(j);
                    float* rl = run_lo + j * chunk;
                    float* rh = run_hi + j * chunk;
                    const float* pl = rl - step * chunk;
                    const float* ph = rh - step * chunk;
#pragma omp simd
                    for (int64_t k = 0; k < c; ++k) {
                        rl[k] = std::min(pl[k], l[k]);
                        rh[k] = std::max(ph[k], h[k]);
                    }
                }
            };
            for (int64_t b = 0; b < m; b += w) {
                const int64_t e = std::min(b + w, m);
                running(b, e - 1, 1, ahead_lo.data(), ahead_hi.data());
                running(e - 1, b, -1, behind_lo.data(), behind_hi.data());
            }
            for (int64_t i = 0; i < n; ++i) {
                const float* bl = &behind_lo[i * chunk];
                const float* bh = &behind_hi[i * chunk];
                const float* al = &ahead_lo[(i + w - 1) * chunk];
                const float* ah = &ahead_hi[(i + w - 1) * chunk];
                float* l = L + i * inner;
                float* h = H + i * inner;
#pragma omp simd
                for (int64_t k = 0; k < c; ++k) {
                    l[k] = std::min(bl[k], al[k]);
                    h[k] = std::max(bh[k], ah[k]);
                }
            }
        }
}

// `values` (n0, n1, n2) -> `lo`, `hi` (each n0 * n1 * n2, C order).
inline void min_max(const float* values, const int64_t (&n)[3], int64_t r, float* lo, float* hi) {
    const int64_t count = n[0] * n[1] * n[2];
    std::copy(values, values + count, lo);
    std::copy(values, values + count, hi);
    along_lines(lo, hi, n[0] * n[1], n[2], r);
    along(lo, hi, n[0], n[1], n[2], r);
    along(lo, hi, 1, n[0], n[1] * n[2], r);
}

}  // namespace noisepaint::dilate

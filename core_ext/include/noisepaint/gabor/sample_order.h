// noisepaint/gabor/sample_order.h — an order of samples that keeps each octave grid's cells together.
//
//   octave_order(model, x, count, lo, hi)
//                  the samples' indices in Morton (Z) order of the sub-cubes of the cells of the
//                  finest octave grid a frequency scale in [lo, hi] uses (varying.h): consecutive
//                  samples then share their home cells on every grid, so the fast varying path
//                  gathers a home cell's box once for all its samples instead of once per visit,
//                  and their sub-cubes, whose candidates it keeps as long.
//
// Grid L has cells of g3.cell 2^-L with corners at their multiples, so a cell of a coarser grid is
// a block of 2^k cells of the finest one, aligned to multiples of 2^k. Morton order visits every
// such aligned block in one run, for every k at once, once the coordinates are shifted by a
// multiple of the coarsest block. Values do not depend on the order (eval_varying_fast is a
// function of the sample), so the order changes only the time.
// ------------------------------------------------------------------------------------------
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "kernel.h"

namespace noisepaint::gabor {

// Sub-cubes a side of a cell, as a power of two: varying_fast.h's kVaryingSubCells = 2 (it checks).
constexpr int kOrderSubBits = 1;

namespace detail {

// The low 21 bits of v spread to every third bit (bit i to bit 3 i).
inline uint64_t spread3(uint64_t v) {
    v &= 0x1fffff;
    v = (v | v << 32) & 0x1f00000000ffffULL;
    v = (v | v << 16) & 0x1f0000ff0000ffULL;
    v = (v | v << 8) & 0x100f00f00f00f00fULL;
    v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
    v = (v | v << 2) & 0x1249249249249249ULL;
    return v;
}

}  // namespace detail

// Non-finite samples and samples beyond kMaxPeriods (which the caller refuses) go last, in their
// own order; if any sample lies that far, the identity (the caller's check then raises).
inline std::vector<uint32_t> octave_order(const Model& model, const double* x, size_t count, double lo, double hi) {
    std::vector<uint32_t> order(count);
    for (size_t i = 0; i < count; ++i) order[i] = static_cast<uint32_t>(i);
    if (count < 2 || count > std::numeric_limits<uint32_t>::max() || !(lo > 0.0) || !(hi >= lo)) return order;
    const int finest = static_cast<int>(std::ceil(std::log2(hi)));
    const int coarsest = static_cast<int>(std::floor(std::log2(lo)));
    // the unit: a sub-cube of the finest grid's cells, so that a cell's samples come sub-cube by
    // sub-cube as well (the candidates of varying_fast.h)
    const double cell = model.g3.cell * std::ldexp(1.0, -finest - kOrderSubBits);
    const double limit = kMaxPeriods / (model.p.frequency * hi);
    // integer cells of the finest grid, and their lower bound
    std::vector<int64_t> c(3 * count);
    std::vector<bool> last(count, false);
    int64_t low[3] = {std::numeric_limits<int64_t>::max(), std::numeric_limits<int64_t>::max(),
                      std::numeric_limits<int64_t>::max()};
    int64_t high[3] = {std::numeric_limits<int64_t>::min(), std::numeric_limits<int64_t>::min(),
                       std::numeric_limits<int64_t>::min()};
    for (size_t i = 0; i < count; ++i) {
        const double* p = x + 3 * i;
        bool ok = true;
        for (int a = 0; a < 3; ++a) {
            if (!(std::fabs(p[a]) <= limit)) {
                if (std::isfinite(p[a])) return order;  // too far: the caller raises
                ok = false;
            }
        }
        last[i] = !ok;
        if (!ok) continue;
        for (int a = 0; a < 3; ++a) {
            const int64_t v = static_cast<int64_t>(std::floor(p[a] / cell));
            c[3 * i + a] = v;
            low[a] = std::min(low[a], v);
            high[a] = std::max(high[a], v);
        }
    }
    // shift by a multiple of the coarsest grid's block (2^(finest - coarsest) cells), then drop
    // low bits until 21 a side hold the span
    const int64_t block = int64_t{1} << std::min(finest - coarsest + kOrderSubBits, 40);
    int shift = 0;
    for (int a = 0; a < 3; ++a) {
        if (low[a] > high[a]) return order;  // no finite sample
        low[a] = (low[a] >= 0 ? low[a] / block : -((-low[a] + block - 1) / block)) * block;
        while (((high[a] - low[a]) >> shift) >= (int64_t{1} << 21)) ++shift;
    }
    std::vector<std::pair<uint64_t, uint32_t>> keyed(count);
    for (size_t i = 0; i < count; ++i) {
        uint64_t key = std::numeric_limits<uint64_t>::max();
        if (!last[i]) {
            key = 0;
            for (int a = 0; a < 3; ++a)
                key |= detail::spread3(static_cast<uint64_t>((c[3 * i + a] - low[a]) >> shift)) << a;
        }
        keyed[i] = {key, static_cast<uint32_t>(i)};
    }
    std::sort(keyed.begin(), keyed.end());
    for (size_t i = 0; i < count; ++i) order[i] = keyed[i].second;
    return order;
}

}  // namespace noisepaint::gabor

// noisepaint/gabor/varying_fast.h — varying.h's noise, fast.
//
//   VaryingScratch                   a worker's cells (each impulse with what it read from the
//                                    fields) and, per octave grid, the impulses gathered for the
//                                    last sample
//   eval_varying_fast(model, x, n, d, F, field, var, dirs, iso, ratio, call, scratch)
//                                    eval_varying's value, the sum in float lanes
//
// eval_varying (varying.h) is the readable version: every impulse drawn, its fields read and its
// kernel filtered in double, one at a time. This one computes the same terms, differing only in
// rounding (tests/test_varying.py holds them together):
//   - an impulse's fields (its scale, its grid weight, the direction there) depend on where it
//     lies, not on the sample: they are read once per cell and call, and kept in a cache;
//   - the impulses an octave grid's kernels can reach the sample from are gathered into arrays,
//     positions relative to its home (a cell of the sample's coarsest grid, a block of 2 cells a
//     side of the finer one): those of the box around the home, reused by the next samples in
//     it (texels in a row), where that box is tight (the frequency scale
//     one value within reach) or the footprint says enough samples share it; else those of the
//     cells within the support's radius of the sample alone (takes_shared). Either set, and the
//     choice, is a function of the sample, so the values do not depend on the samples' order or
//     threads;
//   - from a shared box, a sample sums only the candidates of its sub-cube of the home (the
//     impulses whose support can reach it, shared_candidates), as sums.h does for the plain noise;
//   - the sum runs over those arrays in float with fastmath.h's exp2 and cos, vectorised; an
//     impulse beyond its kernel's support gets envelope 0 there, as in eval_varying.
// ------------------------------------------------------------------------------------------
#pragma once
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "../fastmath.h"
#include "filter.h"
#include "impulses.h"
#include "sample_order.h"
#include "sums.h"
#include "varying.h"

namespace noisepaint::gabor {

// A home's sub-cubes a side (shared_candidates). Half of sums.h's kSubCells: a varying
// sample reads two grids, and the finer one's sub-cubes hold few samples each; with more of them,
// building candidates costs more than the terms it saves.
constexpr int kVaryingSubCells = 2;
static_assert((1 << kOrderSubBits) == kVaryingSubCells, "samples are ordered by the sub-cubes they share");

struct VaryingScratch {
    // what an impulse keeps between samples: its draw, and its fields turned into the constants
    // of its kernel (alpha = 1 / (model.s si^2), its inverse, F0 si ratio; amp = w x grid weight)
    struct Impulse {
        float jit[3], amp, ph, u0, u1, alpha, inv_alpha, freq, di[3], iso;  // iso < 0: the model's
    };
    // A cell's slot is its coordinates mod 32, offset by its grid: a box of up to 32 cells a side
    // never evicts its own cells, neighbouring cells lie side by side in memory, and the grids of
    // a region fall on different slots. A finer grid's boxes reach about 9 cells a side; where the
    // samples' Morton order crosses from block to block, a smaller period evicts the margins the
    // next boxes read again.
    static constexpr int kSlots = 32 * 32 * 32;
    static constexpr int kMax = 4;  // cells with more impulses (Poisson's) bypass the cache
    static size_t slot(const int64_t* c, int L) {
        return static_cast<size_t>(((c[0] + 11 * L) & 31) | ((c[1] + 5 * L) & 31) << 5 | ((c[2] + 19 * L) & 31) << 10);
    }
    // A slot's tag apart from its impulses: a box's visit reads the tags, 40 bytes a cell, and
    // the impulses only of cells with a nonzero grid weight (a finer grid's cells mostly have none).
    struct Tag {
        // the cell itself, not its tag: cell_key gives mirrored cells one tag (-iA ^ iA depends
        // only on i's lowest set bit), and their impulses are alike but not their fields
        int64_t cell[3] = {0, 0, 0};
        uint64_t call = 0;  // call 0 is never used: an empty slot never hits
        int32_t level = 0;
        int16_t count = 0;
        int16_t live = 0;  // impulses with a nonzero amp
        bool holds(const int64_t* c, int L, uint64_t k) const {
            return call == k && cell[0] == c[0] && cell[1] == c[1] && cell[2] == c[2] && level == L;
        }
    };
    std::vector<Tag> tags;          // kSlots, allocated on first use
    std::vector<Impulse> impulses;  // a slot's at its index times the call's stride (gather_octave)
    // the impulses of one grid's cells near the sample with a nonzero grid weight, padded to
    // kLanes with amp 0: positions in cells from the home's corner
    struct Set {
        std::vector<float> pos[3], amp, ph, u0, u1, alpha, inv_alpha, freq, di[3], iso;
        size_t n = 0;
        bool shared = false;  // a home's box (shared_box), reused while the next sample's is the same
        int level = 0;
        uint64_t call = 0, fill = 0;  // fill: which of the scratch's fills this is (Candidates' key)
        int64_t home[3] = {0, 0, 0}, lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
        // the arrays, in one order (shared_candidates copies them so), and what an impulse that
        // adds nothing holds in each (amp 0; alpha 1 keeps the filter's terms finite)
        static constexpr size_t kArrays = 14;
        static constexpr float kPad[kArrays] = {0, 0, 0, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0, -1};
        template <class S>  // Set or const Set: pointers to its arrays, in that order
        static auto arrays(S& s) {
            return std::array{&s.pos[0], &s.pos[1], &s.pos[2], &s.amp, &s.ph, &s.u0, &s.u1, &s.alpha, &s.inv_alpha,
                              &s.freq, &s.di[0], &s.di[1], &s.di[2], &s.iso};
        }
        // room for `count` impulses in every array
        void reserve(size_t count) {
            if (amp.size() >= count) return;
            for (auto* v : arrays(*this)) v->resize(count + count / 2);
        }
        void push(float p0, float p1, float p2, const Impulse& im) {
            if (n == amp.size()) reserve(std::max<size_t>(256, 2 * n));
            pos[0][n] = p0; pos[1][n] = p1; pos[2][n] = p2;
            amp[n] = im.amp; ph[n] = im.ph; u0[n] = im.u0; u1[n] = im.u1;
            alpha[n] = im.alpha; inv_alpha[n] = im.inv_alpha; freq[n] = im.freq;
            di[0][n] = im.di[0]; di[1][n] = im.di[1]; di[2][n] = im.di[2];
            iso[n] = im.iso;
            ++n;
        }
    };
    static constexpr int kSets = 16;  // by grid level mod 16 (fields span at most 12 octaves)
    Set sets[kSets];
    uint64_t fills = 0;
    // the impulses of a shared set that can reach one sub-cube of its home (shared_candidates)
    struct Candidates {
        Set set;
        uint64_t fill = 0;  // the set's fill they were taken from (0: none)
        int sub = -1;
        uint32_t bound = 0;  // the bits of the largest b_k they serve
    };
    Candidates candidates[kSets];
};

namespace detail {

// An impulse's constants from its draw and fields (VaryingScratch::Impulse).
inline VaryingScratch::Impulse varying_impulse(const Model& model, const ReferenceImpulse& im, const ImpulseFields& f) {
    VaryingScratch::Impulse out;
    for (int a = 0; a < 3; ++a) {
        out.jit[a] = im.jit[a];
        out.di[a] = static_cast<float>(f.di[a]);
    }
    out.amp = static_cast<float>(im.w * f.grid_weight);
    out.ph = (model.p.zero_phase ? 0.0f : im.ph) + static_cast<float>(model.p.phase_offset);
    out.u0 = im.u0;
    out.u1 = im.u1;
    const double inv_alpha = model.s * f.si * f.si;
    out.alpha = static_cast<float>(1.0 / inv_alpha);
    out.inv_alpha = static_cast<float>(inv_alpha);
    out.freq = static_cast<float>(model.p.frequency * f.si * f.ratio);
    out.iso = static_cast<float>(f.iso);
    return out;
}

// impulse_fields (varying.h), its grid weight without libm: log2 s_i = k + t with t in [0, 1)
// (split_log2), so |log2 s_i - L| < 1 leaves k = L (weight cos(pi blend(t) / 2)) or k = L - 1
// (sin(pi blend(t) / 2)); both from quarter_sincos. libm's calls were most of a cell miss.
inline void impulse_fields_fast(const VoxelField& field, const DirectionVoxels* dirs, const VoxelField* iso,
                                const VoxelField* ratio, const double* xi, int L, ImpulseFields& f) {
    // at() clamps to [lo, hi]: a field of one value is that value, read without its voxels
    // (directions or isotropy alone leave the scale field constant)
    const auto read = [xi](const VoxelField& v) { return v.lo == v.hi ? v.lo : v.at(xi); };
    f.si = read(field);
    double t;
    const int k = split_log2(f.si, &t);
    if (k != L && k != L - 1) {
        f.grid_weight = 0.0;
        return;
    }
    double c, s;
    quarter_sincos(blend(t), &c, &s);
    const double rel = f.si * pow2i(-L);
    f.grid_weight = (k == L ? c : s) * rel * std::sqrt(rel);
    if (f.grid_weight == 0.0) return;  // the finer grid below its blend's start
    if (dirs) dirs->at(xi, f.di);
    if (iso) f.iso = read(*iso);
    if (ratio) f.ratio = read(*ratio);
}

// Gather into `set` the impulses of grid L's `box` that can reach the sample. A shared box
// (shared_box) is taken whole, and kept for the next samples of the home; a sample's own
// (octave_box) only where a cell's nearest point lies within the support's radius at the
// smallest scale served, sqrt(kExtent2 (alpha_max + max b_k)): the envelope is 0 beyond it.
// u: the sample in cells, home its cell.
inline void gather_octave(const Model& model, const VaryingSample& st, const VoxelField& field,
                          const DirectionVoxels* dirs, const VoxelField* iso, const VoxelField* ratio,
                          const OctaveBox& box, bool shared, int L, const double* u, const int64_t* home,
                          uint64_t call, VaryingScratch& sc, VaryingScratch::Set& set) {
    if (shared) {
        bool same = set.shared && set.call == call && set.level == L;
        for (int a = 0; a < 3; ++a)
            same = same && set.home[a] == home[a] && set.lo[a] == box.lo[a] && set.hi[a] == box.hi[a];
        if (same) return;
    }
    set.shared = shared;
    set.call = call;
    set.level = L;
    for (int a = 0; a < 3; ++a) {
        set.home[a] = home[a];
        set.lo[a] = box.lo[a];
        set.hi[a] = box.hi[a];
    }
    set.n = 0;
    set.fill = ++sc.fills;
    // a slot holds `stride` impulses: the model's per cell, kMax for Poisson's (a tag names its
    // call, so another call's stride reads none of what this one stores)
    const int stride = st.poisson ? VaryingScratch::kMax : std::min(model.g3.per_cell, VaryingScratch::kMax);
    if (sc.tags.empty()) sc.tags.resize(VaryingScratch::kSlots);
    if (sc.impulses.size() < static_cast<size_t>(VaryingScratch::kSlots * stride))
        sc.impulses.resize(static_cast<size_t>(VaryingScratch::kSlots * stride));
    VaryingScratch::Impulse spill;
    const double r2 = shared ? std::numeric_limits<double>::infinity()
                             : kExtent2 / std::min(box.inv_p[0], std::min(box.inv_p[1], box.inv_p[2])) /
                                   (box.cell * box.cell);
    const auto gap = [](double c, double v) { return std::max(std::max(c - v, v - (c + 1.0)), 0.0); };
    for (int64_t c2 = box.lo[2]; c2 <= box.hi[2]; ++c2) {
        const double dz = gap(static_cast<double>(c2), u[2]), rz = r2 - dz * dz;
        if (!(rz > 0.0)) continue;
        for (int64_t c1 = box.lo[1]; c1 <= box.hi[1]; ++c1) {
            const double dy = gap(static_cast<double>(c1), u[1]), rest = rz - dy * dy;
            if (!(rest > 0.0)) continue;
            const double w = std::sqrt(rest);
            const int64_t first = shared ? box.lo[0] : std::max(box.lo[0], static_cast<int64_t>(std::floor(u[0] - w)));
            const int64_t last = shared ? box.hi[0] : std::min(box.hi[0], static_cast<int64_t>(std::floor(u[0] + w)));
            for (int64_t c0 = first; c0 <= last; ++c0) {
                const int64_t idx[3] = {c0, c1, c2};
                const float o[3] = {static_cast<float>(c0 - home[0]), static_cast<float>(c1 - home[1]),
                                    static_cast<float>(c2 - home[2])};
                const size_t at = VaryingScratch::slot(idx, L);
                VaryingScratch::Tag& t = sc.tags[at];
                VaryingScratch::Impulse* held = sc.impulses.data() + at * stride;
                if (!t.holds(idx, L, call)) {
                    const uint64_t tag = cell_key(c0, c1, c2, L, model.seed_k);
                    const uint32_t key = fold32(tag);
                    const int count = st.poisson ? reference_poisson_count(tag, model.g3.mean_per_cell) : model.g3.per_cell;
                    const bool keep = count <= VaryingScratch::kMax;
                    int live = 0;
                    for (int j = 0; j < count; ++j) {
                        const ReferenceImpulse im = reference_impulse(key, static_cast<uint32_t>(j), 3, st.poisson);
                        double p[3];
                        impulse_position(box, idx, im.jit, p);
                        ImpulseFields f;
                        impulse_fields_fast(field, dirs, iso, ratio, p, L, f);
                        VaryingScratch::Impulse& out = keep ? held[j] : spill;
                        out = varying_impulse(model, im, f);
                        live += out.amp != 0.0f;
                        if (!keep && out.amp != 0.0f) set.push(o[0] + out.jit[0], o[1] + out.jit[1], o[2] + out.jit[2], out);
                    }
                    if (!keep) continue;
                    for (int a = 0; a < 3; ++a) t.cell[a] = idx[a];
                    t.level = L;
                    t.call = call;
                    t.count = static_cast<int16_t>(count);
                    t.live = static_cast<int16_t>(live);
                }
                if (t.live == 0) continue;
                for (int j = 0; j < t.count; ++j) {
                    const auto& im = held[j];
                    if (im.amp != 0.0f) set.push(o[0] + im.jit[0], o[1] + im.jit[1], o[2] + im.jit[2], im);
                }
            }
        }
    }
    // pad to whole lanes with impulses that add nothing
    const VaryingScratch::Impulse none = {{0, 0, 0}, 0, 0, 0, 0, 1, 1, 0, {0, 0, 0}, -1};
    while (set.n % kLanes) set.push(0.0f, 0.0f, 0.0f, none);
}

// A shared set holds every impulse that can reach any point of its home, a hundred or more;
// one sample's support holds a fraction. As sums.h does for the plain noise, the home is
// cut into kVaryingSubCells^3 sub-cubes, and a sample sums the candidates of its own: the impulses of the
// set whose support can reach the sub-cube for a sample whose footprint's largest b_k is at most
// `bound` (the sample's, rounded up to a power of two so that neighbours share them: b_k is
// small beside alpha at texel-sized footprints, so a looser bound keeps few more). The others add an
// exact 0 there: q = 2 pi^2 sum pd_k^2 / (alpha + b_k) >= 2 pi^2 |d|^2 / (alpha + b_max), which
// reaches kQMax where the taper ends once |d|^2 >= kExtent2 (alpha + b_max); the test keeps a
// margin of 1e-3 over float rounding. Which impulses are candidates, and their order, depend on
// the set, the sub-cube and the bound, all functions of the sample.
inline const VaryingScratch::Set& shared_candidates(const VaryingScratch::Set& set, const float* f, float cell,
                                                     float b_max, int block, VaryingScratch::Candidates& out) {
    int sub = 0;
    float lo[3];
    const float side = static_cast<float>(block) / kVaryingSubCells;
    for (int a = 0; a < 3; ++a) {
        const int c = std::min(kVaryingSubCells - 1, static_cast<int>(f[a] / side));
        sub = sub * kVaryingSubCells + c;
        lo[a] = static_cast<float>(c) * side;
    }
    // rounded up to a power of two
    uint32_t bits;
    std::memcpy(&bits, &b_max, sizeof bits);
    bits = (bits + 0x7fffffu) & ~0x7fffffu;
    float bound;
    std::memcpy(&bound, &bits, sizeof bound);
    if (out.fill == set.fill && out.sub == sub && out.bound == bits) return out.set;
    out.fill = set.fill;
    out.sub = sub;
    out.bound = bits;
    VaryingScratch::Set& c = out.set;
    c.reserve(set.n + kLanes);
    using Set = VaryingScratch::Set;
    constexpr int kArrays = static_cast<int>(Set::kArrays);
    const float* from[kArrays];
    float* to[kArrays];
    {
        const auto source = Set::arrays(set);
        const auto target = Set::arrays(c);
        static_assert(std::tuple_size<decltype(source)>::value == Set::kArrays, "kPad has one value an array");
        for (int k = 0; k < kArrays; ++k) {
            from[k] = source[k]->data();
            to[k] = target[k]->data();
        }
    }
    constexpr const float* kPad = Set::kPad;
    const float limit = static_cast<float>(kExtent2) * 1.001f / (cell * cell);
    const int n = static_cast<int>(set.n);  // a multiple of kLanes; padding has alpha 1, amp 0
    int m = 0;
#if defined(__AVX512F__)
    static_assert(kLanes == 16, "one vector of 16 floats per step");
    const __m512 zero = _mm512_setzero_ps(), vlimit = _mm512_set1_ps(limit), vbound = _mm512_set1_ps(bound);
    const auto gap = [&](__m512 p, float l) NOISEPAINT_INLINE_LAMBDA {
        const __m512 below = _mm512_sub_ps(_mm512_set1_ps(l), p), above = _mm512_sub_ps(p, _mm512_set1_ps(l + side));
        const __m512 out = _mm512_max_ps(below, above);
        return _mm512_max_ps(out, zero);
    };
    for (int base = 0; base < n; base += 16) {
        const __m512 g0 = gap(_mm512_loadu_ps(from[0] + base), lo[0]), g1 = gap(_mm512_loadu_ps(from[1] + base), lo[1]),
                     g2 = gap(_mm512_loadu_ps(from[2] + base), lo[2]);
        const __m512 d2 = _mm512_fmadd_ps(g2, g2, _mm512_fmadd_ps(g1, g1, _mm512_mul_ps(g0, g0)));
        const __m512 r2 = _mm512_mul_ps(vlimit, _mm512_add_ps(_mm512_loadu_ps(from[7] + base), vbound));
        const __mmask16 keep = _mm512_cmp_ps_mask(d2, r2, _CMP_LT_OQ) &
                               _mm512_cmp_ps_mask(_mm512_loadu_ps(from[3] + base), zero, _CMP_NEQ_OQ);
        // compressed in registers, stored whole (a compressing store to memory is slow on Intel
        // cores); the arrays have kLanes of slack
        for (int k = 0; k < kArrays; ++k)
            _mm512_storeu_ps(to[k] + m, _mm512_maskz_compress_ps(keep, _mm512_loadu_ps(from[k] + base)));
        m += __builtin_popcount(static_cast<unsigned>(keep));
    }
#else
    const auto gap = [side](float p, float l) { return std::max(std::max(l - p, p - (l + side)), 0.0f); };
    for (int i = 0; i < n; ++i) {  // branch-free: always store, advance when kept
        const float g0 = gap(from[0][i], lo[0]), g1 = gap(from[1][i], lo[1]), g2 = gap(from[2][i], lo[2]);
        for (int k = 0; k < kArrays; ++k) to[k][m] = from[k][i];
        m += (g0 * g0 + g1 * g1 + g2 * g2 < limit * (from[7][i] + bound) && from[3][i] != 0.0f) ? 1 : 0;
    }
#endif
    const int padded = (m + kLanes - 1) / kLanes * kLanes;
    for (int k = 0; k < kArrays; ++k)
        for (int i = m; i < padded; ++i) to[k][i] = kPad[k];
    c.n = static_cast<size_t>(padded);
    return c;
}

// Grid L's box as neighbouring samples can share it: every cell an impulse reaching any point of
// the sample's home (`block` cells a side from `home`) can lie in (floor(-e) .. block - 1 +
// floor(1 + e) cells from it), e the support's half-extent in cells at the smallest scale served
// rounded down to an eighth of an octave (a larger support). It holds octave_box's cells, and
// changes only with the home and at those steps; the envelope is 0 for the impulses it adds.
inline OctaveBox shared_box(const Model& model, const VaryingSample& st, int L, const int64_t* home, int64_t block) {
    OctaveBox box;
    box.base = std::ldexp(1.0, L);
    box.cell = model.g3.cell / box.base;
    const double s_min = std::max(st.s_low, octave_floor(L));
    const double s_step = std::exp2(std::floor(8.0 * std::log2(s_min)) / 8.0);
    double ext[3];
    support_extents(model, st.fb, std::min(s_min, s_step), ext);
    for (int a = 0; a < 3; ++a) {
        const double e = ext[a] / box.cell;
        box.lo[a] = home[a] + static_cast<int64_t>(std::floor(-e));
        box.hi[a] = home[a] + (block - 1) + static_cast<int64_t>(std::floor(1.0 + e));
    }
    return box;
}

// Whether a sample takes grid L's shared box (else its own gather). Where the frequency scale is
// one value within reach (isotropy and direction fields alone, or inside a region painted
// evenly), every kernel has the size the box is made for: it is tight, and the next samples of
// the home reuse it. Where the scale varies, the box holds the largest kernels for every
// point of the cell, several times the sample's own reach (estimated by Steiner's formula: the
// cells whose nearest point lies within r of a point fill about the unit cube grown by r,
// 1 + 6 r + 3 pi r^2 + 4/3 pi r^3); it pays only where the footprint says that samples lie
// closer than a cell, so that about block cell / spacing of them share it (a home of `block`
// cells a side). The choice depends on the sample alone, so values do not depend on the samples'
// order or threads.
inline bool takes_shared(const Model& model, const VaryingSample& st, const OctaveBox& own, const OctaveBox& shared,
                         int64_t block) {
    if (st.s_low == st.s_high) return true;
    // b_k = c l_k with c = 4 pi^2 sigma^2 and l_k the footprint's squared lengths (footprint_basis)
    const double b = std::sqrt(st.fb.b[0] * std::max(st.fb.b[1], 1e-12 * st.fb.b[0]));
    if (!(b > 0.0)) return false;  // unfiltered: no spacing to go by
    const double sigma = model.p.filter_sigma;
    const double spacing = std::sqrt(b) / (2.0 * kPi * sigma);  // the footprint's geometric mean length
    const double r = std::sqrt(kExtent2 / std::min(own.inv_p[0], std::min(own.inv_p[1], own.inv_p[2]))) / own.cell;
    double own_cells = 1.0, shared_cells = 1.0;
    for (int a = 0; a < 3; ++a) {
        own_cells *= static_cast<double>(own.hi[a] - own.lo[a] + 1);
        shared_cells *= static_cast<double>(shared.hi[a] - shared.lo[a] + 1);
    }
    const double near = std::min(own_cells, 1.0 + r * (6.0 + r * (3.0 * kPi + r * (4.0 / 3.0) * kPi)));
    return shared_cells < near * std::max(1.0, double(block) * own.cell / spacing);
}

// How the sample turns an impulse's uniforms (and the direction where it lies) into its
// frequency direction m, mu = F0 s_i m (impulse_term's cases): aligned kernels; aligned with the
// direction where each impulse lies; spread by an angle around the sample's frame, or on a
// spherical cap (solid), or on the sphere and projected into the tangent plane (isotropic
// surface); spread by an angle around the direction where each impulse lies. Each is its own
// loop: a branch on a loop invariant inside one is unswitched into copies the compiler did not
// vectorise.
enum class VaryingDirections { Aligned, Field, SpreadAngle, SpreadCap, SpreadProjected, FieldSpread };

// The sum over one gathered set, in float. f: the sample in cells from the home's corner.
template <VaryingDirections Mode, bool Filtered>
inline float varying_set_sum(const Model& model, const VaryingSample& st, const VaryingScratch::Set& set,
                             const float* f, float cell) {
    // per-sample constants as named scalars: arrays indexed inside the loop keep it from
    // vectorising
    const auto fl = [](double v) { return static_cast<float>(v); };
    const float e00 = fl(st.fb.e[0][0]), e01 = fl(st.fb.e[0][1]), e02 = fl(st.fb.e[0][2]);
    const float e10 = fl(st.fb.e[1][0]), e11 = fl(st.fb.e[1][1]), e12 = fl(st.fb.e[1][2]);
    const float e20 = fl(st.fb.e[2][0]), e21 = fl(st.fb.e[2][1]), e22 = fl(st.fb.e[2][2]);
    const float b0 = Filtered ? fl(st.fb.b[0]) : 0.0f, b1 = Filtered ? fl(st.fb.b[1]) : 0.0f;  // b_2 = 0
    const float a0 = fl(st.u0[0]), a1 = fl(st.u0[1]), a2 = fl(st.u0[2]);
    const float n0 = fl(st.fr.n[0]), n1 = fl(st.fr.n[1]), n2 = fl(st.fr.n[2]);
    const float E0 = fl(st.fr.E[0]), E1 = fl(st.fr.E[1]), E2 = fl(st.fr.E[2]), E3 = fl(st.fr.E[3]),
                E4 = fl(st.fr.E[4]), E5 = fl(st.fr.E[5]), E6 = fl(st.fr.E[6]), E7 = fl(st.fr.E[7]),
                E8 = fl(st.fr.E[8]);
    const float co = fl(model.cos_o), so = fl(model.sin_o);
    constexpr bool angle = Mode == VaryingDirections::SpreadAngle || Mode == VaryingDirections::FieldSpread;
    constexpr bool project = Mode == VaryingDirections::SpreadProjected;
    const float own_iso = st.spec.iso;
    const float x0 = st.spec.axis[0], x1 = st.spec.axis[1], x2 = st.spec.axis[2];
    const float q0 = st.spec.perp1[0], q1 = st.spec.perp1[1], q2 = st.spec.perp1[2];
    const float w0 = st.spec.perp2[0], w1 = st.spec.perp2[1], w2 = st.spec.perp2[2];
    const float f0 = f[0], f1 = f[1], f2 = f[2];
    const float two_pi2 = static_cast<float>(2.0 * kPi * kPi), half_log2e = 0.5f * 1.4426950408889634f;
    const float* __restrict P0 = set.pos[0].data();
    const float* __restrict P1 = set.pos[1].data();
    const float* __restrict P2 = set.pos[2].data();
    const float* __restrict AMP = set.amp.data();
    const float* __restrict PH = set.ph.data();
    const float* __restrict U0 = set.u0.data();
    const float* __restrict U1 = set.u1.data();
    const float* __restrict AL = set.alpha.data();
    const float* __restrict IA = set.inv_alpha.data();
    const float* __restrict FR = set.freq.data();
    const float* __restrict D0 = set.di[0].data();
    const float* __restrict D1 = set.di[1].data();
    const float* __restrict D2 = set.di[2].data();
    const float* __restrict ISO = set.iso.data();
    const int count = static_cast<int>(set.n);
    float sum = 0.0f;
#pragma omp simd reduction(+ : sum)
    for (int i = 0; i < count; ++i) {
        const float dx0 = (f0 - P0[i]) * cell, dx1 = (f1 - P1[i]) * cell, dx2 = (f2 - P2[i]) * cell;
        const float pd0 = e00 * dx0 + e01 * dx1 + e02 * dx2;
        const float pd1 = e10 * dx0 + e11 * dx1 + e12 * dx2;
        const float pd2 = e20 * dx0 + e21 * dx1 + e22 * dx2;
        // q = 2 pi^2 sum pd_k^2 / (alpha + b_k); shrink_k = alpha / (alpha + b_k)
        const float r0 = Filtered ? 1.0f / (AL[i] + b0) : IA[i];
        const float r1 = Filtered ? 1.0f / (AL[i] + b1) : IA[i];
        const float q = two_pi2 * (pd0 * pd0 * r0 + pd1 * pd1 * r1 + pd2 * pd2 * IA[i]);
        const float envelope = window_envelope(q);
        float weight = AMP[i];
        // the kernel's frame from the direction where the impulse lies, in the sample's tangent
        // plane, weighted |Pd|^2 / |d|^2 (Field modes)
        float g0 = 0.0f, g1 = 0.0f, g2 = 0.0f, h0 = 0.0f, h1 = 0.0f, h2 = 0.0f;
        if (Mode == VaryingDirections::Field || Mode == VaryingDirections::FieldSpread) {
            const float dn = D0[i] * n0 + D1[i] * n1 + D2[i] * n2;
            float t0 = D0[i] - dn * n0, t1 = D1[i] - dn * n1, t2 = D2[i] - dn * n2;
            const float tl2 = t0 * t0 + t1 * t1 + t2 * t2;
            const float dl2 = D0[i] * D0[i] + D1[i] * D1[i] + D2[i] * D2[i];
            const bool ok = tl2 > 1e-24f * dl2;
            weight = ok ? weight * tl2 / dl2 : 0.0f;
            const float it = ok ? 1.0f / std::sqrt(tl2) : 0.0f;
            t0 *= it;
            t1 *= it;
            t2 *= it;
            const float c0 = n1 * t2 - n2 * t1, c1 = n2 * t0 - n0 * t2, c2 = n0 * t1 - n1 * t0;
            g0 = co * t0 + so * c0; g1 = co * t1 + so * c1; g2 = co * t2 + so * c2;
            h0 = -so * t0 + co * c0; h1 = -so * t1 + co * c1; h2 = -so * t2 + co * c2;
        }
        float m0, m1, m2;  // the frequency direction, mu = F0 s_i m
        if (Mode == VaryingDirections::Aligned) {
            m0 = a0; m1 = a1; m2 = a2;
        } else if (Mode == VaryingDirections::Field) {
            m0 = g0; m1 = g1; m2 = g2;
        } else {
            // reference_direction: an angle spread around the frame's first axis, or a direction
            // on the spherical cap around spec.axis; project_direction into the tangent plane
            float v0, v1, v2;
            const float iso = ISO[i] >= 0.0f ? ISO[i] : own_iso;
            if constexpr (angle) {
                const float y = iso * (2.0f * U0[i] - 1.0f) * 0.25f;
                v0 = cos2pi(y);
                v1 = cos2pi(y - 0.25f);
                v2 = 0.0f;
            } else {
                const float ct = 1.0f - iso * U0[i];
                const float sq = 1.0f - ct * ct;
                const float sn = std::sqrt(sq > 0.0f ? sq : 0.0f);
                const float c = cos2pi(U1[i]), s = cos2pi(U1[i] - 0.25f);
                v0 = ct * x0 + sn * (c * q0 + s * w0);
                v1 = ct * x1 + sn * (c * q1 + s * w1);
                v2 = ct * x2 + sn * (c * q2 + s * w2);
            }
            if constexpr (project) {
                const float vn = v0 * n0 + v1 * n1 + v2 * n2;
                v0 -= vn * n0;
                v1 -= vn * n1;
                v2 -= vn * n2;
                const float len2 = v0 * v0 + v1 * v1 + v2 * v2;
                const bool ok = len2 > 0.0f;
                weight = ok ? weight * len2 : 0.0f;
                const float il = ok ? 1.0f / std::sqrt(len2) : 0.0f;
                v0 *= il;
                v1 *= il;
                v2 *= il;
            }
            if (Mode == VaryingDirections::FieldSpread) {
                m0 = g0 * v0 + h0 * v1; m1 = g1 * v0 + h1 * v1; m2 = g2 * v0 + h2 * v1;
            } else {
                m0 = E0 * v0 + E1 * v1 + E2 * v2; m1 = E3 * v0 + E4 * v1 + E5 * v2; m2 = E6 * v0 + E7 * v1 + E8 * v2;
            }
        }
        const float Fi = FR[i];
        const float pm0 = Fi * (e00 * m0 + e01 * m1 + e02 * m2);
        const float pm1 = Fi * (e10 * m0 + e11 * m1 + e12 * m2);
        const float pm2 = Fi * (e20 * m0 + e21 * m1 + e22 * m2);
        float phase = PH[i], amplitude = 1.0f, decay = 1.0f;
        if (Filtered) {
            const float s0 = AL[i] * r0, s1 = AL[i] * r1;
            phase += pd0 * pm0 * s0 + pd1 * pm1 * s1 + pd2 * pm2;
            amplitude = std::sqrt(s0 * s1);
            decay = exp2_neg(-half_log2e * (pm0 * pm0 * s0 * b0 + pm1 * pm1 * s1 * b1));
        } else {
            phase += pd0 * pm0 + pd1 * pm1 + pd2 * pm2;
        }
        sum += weight * amplitude * envelope * decay * cos2pi(phase);
    }
    return sum;
}

template <VaryingDirections Mode>
inline float varying_set_sum(const Model& model, const VaryingSample& st, const VaryingScratch::Set& set,
                             const float* f, float cell, bool filtered) {
    return filtered ? varying_set_sum<Mode, true>(model, st, set, f, cell)
                    : varying_set_sum<Mode, false>(model, st, set, f, cell);
}

}  // namespace detail

// call: the caller's call id (nonzero, one per set of fields): the cache's entries hold one call's.
inline double eval_varying_fast(const Model& model, const double* x, const double* n, const double* d, const double* F,
                                const VoxelField& field, double* var, const DirectionVoxels* dirs,
                                const VoxelField* iso, const VoxelField* ratio, uint64_t call, VaryingScratch& sc) {
    detail::VaryingSample st;
    double value;
    if (!detail::varying_sample(model, x, n, d, F, field, dirs, iso, ratio, var, &value, st) || st.zero)
        return value;
    const DirectionVoxels* impulse_dirs = st.dirs ? dirs : nullptr;
    const VoxelField* impulse_iso = st.iso ? iso : nullptr;
    const bool filtered = st.fb.b[0] > 0.0 || st.fb.b[1] > 0.0;
    using detail::VaryingDirections;
    VaryingDirections mode = st.dirs ? VaryingDirections::Field : VaryingDirections::Aligned;
    if (st.fr.var) {
        const bool angle = st.spec.kind == Kind::Angle;
        if (st.dirs && angle && !st.fr.project) mode = VaryingDirections::FieldSpread;
        else if (!st.dirs && angle && !st.fr.project) mode = VaryingDirections::SpreadAngle;
        else if (!st.dirs && !angle && !st.fr.project) mode = VaryingDirections::SpreadCap;
        else if (!st.dirs && !angle && st.fr.project) mode = VaryingDirections::SpreadProjected;
        else return eval_varying(model, x, n, d, F, field, var, dirs, iso, ratio);  // no such domain today
    }
    double sum = 0.0;
    for (int L = st.first; L <= st.last; ++L) {
        const detail::OctaveBox own = detail::octave_box(model, st, x, L);
        // the home: a cell of the sample's coarsest grid, a block of 2 cells a side of a finer
        // one (the coarser grid's cell), which holds 8 times as many samples to share its box
        const int64_t block = L > st.first ? 2 : 1;
        int64_t home[3];
        double u[3];
        float f[3];
        for (int a = 0; a < 3; ++a) {
            u[a] = x[a] / own.cell;
            const int64_t c = static_cast<int64_t>(std::floor(u[a]));
            home[a] = (c >= 0 ? c / block : -((-c + block - 1) / block)) * block;
            f[a] = static_cast<float>(u[a] - static_cast<double>(home[a]));
        }
        const detail::OctaveBox shared = detail::shared_box(model, st, L, home, block);
        const bool share = detail::takes_shared(model, st, own, shared, block);
        const detail::OctaveBox& box = share ? shared : own;
        auto& set = sc.sets[static_cast<unsigned>(L) % VaryingScratch::kSets];
        detail::gather_octave(model, st, field, impulse_dirs, impulse_iso, ratio, box, share, L, u, home, call, sc,
                              set);
        const float cell = static_cast<float>(box.cell);
        const float b_max = filtered ? static_cast<float>(std::max(st.fb.b[0], st.fb.b[1])) : 0.0f;
        const unsigned slot = static_cast<unsigned>(L) % VaryingScratch::kSets;
        const VaryingScratch::Set& terms =
            share ? detail::shared_candidates(set, f, cell, b_max, static_cast<int>(block), sc.candidates[slot]) : set;
        float part;
        switch (mode) {
#define NOISEPAINT_VARYING_CASE(M) \
    case VaryingDirections::M:                                                                          \
        part = detail::varying_set_sum<VaryingDirections::M>(model, st, terms, f, cell, filtered);     \
        break;
            NOISEPAINT_VARYING_CASE(Aligned)
            NOISEPAINT_VARYING_CASE(Field)
            NOISEPAINT_VARYING_CASE(SpreadAngle)
            NOISEPAINT_VARYING_CASE(SpreadCap)
            NOISEPAINT_VARYING_CASE(SpreadProjected)
            NOISEPAINT_VARYING_CASE(FieldSpread)
#undef NOISEPAINT_VARYING_CASE
            default: part = 0.0f;
        }
        sum += part;
    }
    return st.norm * sum;
}

}  // namespace noisepaint::gabor

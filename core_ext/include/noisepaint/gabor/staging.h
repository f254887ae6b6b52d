// noisepaint/gabor/staging.h — one worker's state, and a sample's level in two steps.
//
//   Scratch                 everything one worker keeps between samples: gathered impulses, the
//                           sums' terms, the set-up memo, the lane set-ups, the last tangent frame
//   stage_level<D>(...)     a sample's set-up, memoised while the inputs repeat bit for bit
//   finish_level<D>(...)    its impulses and sum
//   take_lane<D>(...)       lane j of the lane set-ups as a sample's set-up
//   run_stages(...)         samples staged one ahead of their sums
//
// Nothing kept here changes a value: every reuse is keyed by the call (a counter the bindings
// advance) and by bit-identical inputs, and a reused quantity is the one a fresh computation
// would give.
// ------------------------------------------------------------------------------------------
#pragma once
#include <cstdint>
#include <cstring>

#include "fast_setups.h"
#include "sums.h"
#include "varying_fast.h"

namespace noisepaint::gabor {

// Bitwise equality of two doubles (the memos compare their keys so: -0 and 0 differ, a NaN
// equals itself).
NOISEPAINT_INLINE bool same_bits(double a, double b) {
    uint64_t x, y;
    std::memcpy(&x, &a, sizeof x);
    std::memcpy(&y, &b, sizeof y);
    return x == y;
}

// The inputs prepare_kernel depends on, as bits: neighbouring samples (texels of one
// triangle, pixels of one plane, any unfiltered sweep) often repeat them exactly. The
// footprint F first (it changes most), then "the rest" (the lobe, the frequency basis, the
// normal, the grid level, the flags).
template <int D>
struct PrepareKey {
    static constexpr int kF = 2 * D;                              // F's entries
    static constexpr int kNormal = kF + 2 * D * D + 3 * D;       // where the normal is
    double v[2 * D * D + 2 * D + 3 * D + 8] = {};
    // set_f and set_rest write the key; they are apart because a run of samples whose rest is
    // known to repeat (stage_level's rest_known) writes only F for a new set-up: every filtered
    // sample of a perspective view has one, and writing or comparing the rest each time costs
    // as much as a cheap sample's sum.
    void set_f(const double* F) {
        for (int k = 0; k < kF; ++k) v[k] = F ? F[k] : 0.0;
    }
    void set_rest(double cell, int level, const double* A, const double* SG, const double* F, const Frequency<D>& fr,
                  bool want_var) {
        double* o = v + kF;
        std::memcpy(o, A, sizeof(double) * D * D);
        o += D * D;
        std::memcpy(o, SG, sizeof(double) * D * D);
        o += D * D;
        std::memcpy(o, fr.E, sizeof(double) * 3 * D);
        o += 3 * D;
        std::memcpy(o, fr.n, sizeof(double) * 3);
        o += 3;
        o[0] = cell;
        o[1] = static_cast<double>(level);
        o[2] = flags(F, fr, want_var);
        o[3] = fr.v0[0];
        o[4] = fr.v0[1];
    }
    bool f_matches(const double* F) const {
        for (int k = 0; k < kF; ++k)
            if (!same_bits(v[k], F ? F[k] : 0.0)) return false;
        return true;
    }
    // Compares the stored key with these inputs, in its order, without writing them anywhere
    // first: a key built by scalar stores and compared at once with wide loads (memcmp) waits
    // on store forwarding. Bits are compared. Returns 0 (different),
    // 1 (equal but for the normal) or 2 (equal).
    int match(double cell, int level, const double* A, const double* SG, const double* F, const Frequency<D>& fr,
              bool want_var) const {
        return f_matches(F) ? rest_match(cell, level, A, SG, F, fr, want_var) : 0;
    }
    // match() for all but F.
    int rest_match(double cell, int level, const double* A, const double* SG, const double* F, const Frequency<D>& fr,
                   bool want_var) const {
        const double* o = v + kF;
        for (int k = 0; k < D * D; ++k)
            if (!same_bits(*o++, A[k])) return 0;
        for (int k = 0; k < D * D; ++k)
            if (!same_bits(*o++, SG[k])) return 0;
        for (int k = 0; k < 3 * D; ++k)
            if (!same_bits(*o++, fr.E[k])) return 0;
        bool normal = true;
        for (int k = 0; k < 3; ++k) normal = same_bits(*o++, fr.n[k]) && normal;
        if (!same_bits(o[0], cell) || !same_bits(o[1], static_cast<double>(level)) ||
            !same_bits(o[2], flags(F, fr, want_var)))
            return 0;
        if (!same_bits(o[3], fr.v0[0]) || !same_bits(o[4], fr.v0[1])) return 0;
        return normal ? 2 : 1;
    }
    static double flags(const double* F, const Frequency<D>& fr, bool want_var) {
        return static_cast<double>((F ? 1 : 0) | (fr.var ? 2 : 0) | (fr.project ? 4 : 0) | (want_var ? 8 : 0) |
                                   (fr.plain ? 16 : 0));
    }
    void set_normal(const double* n) {
        for (int k = 0; k < 3; ++k) v[kNormal + k] = n[k];
    }
};

// The last set-ups of one scratch, in two slots: a sample's set-up is staged while the
// previous sample, whose set-up may be the other slot's, still waits for its sum (stage_level).
template <int D>
struct PrepareMemo {
    struct Slot {
        PrepareKey<D> key;
        Prepared<D> prepared;
        uint64_t generation = 0;  // of this set-up: what was derived from another one is stale
        uint64_t rest = 0;        // the key's rest is the current one while this is rest_stamp
        // a lane set-up's run and frame (take_lane), whose shared fields it holds; 0: none
        uint64_t lanes = 0, lanes_frame = 0;
    };
    bool valid = false;
    uint64_t call = 0;
    uint64_t generation = 0;  // counts set-ups
    uint64_t rest_stamp = 0;  // changes whenever the key's rest may have (the last slot always has it)
    int last = 0;             // the slot of the last sample staged
    Slot slot[2];
};

// Impulses gathered for one sample, and everything one worker keeps between samples. One per
// worker; cache-line aligned so that two workers' scratches never share a line (the memo at its
// end is written for every sample).
struct alignas(64) Scratch : SumScratch {
    PrepareMemo<2> memo2;
    PrepareMemo<3> memo3;
    SetupLanes2 lanes2;
    SetupLanes3 lanes3;
    struct LaneFrame {  // run_surface_lanes: each lane's frame
        Frequency<3> fr;  // a copy where the frame changed; else see at
        GenSpec spec;
        uint64_t stamp;
        bool valid;  // false: no value (non-finite, degenerate)
        int at;    // the lane holding this lane's frame
    } lane_frames[kSetupLanes];
    struct Frame {  // eval_surface's last tangent frame
        bool valid = false, degenerate = false;
        uint64_t stamp = 0;  // counts the frames computed
        uint64_t call = 0;  // the frame depends on the model too: kept within one call
        double key[7];      // n, d (zeros without one), 1 with a direction
        Frequency<3> fr;
        GenSpec spec;
        void set(const double* n, const double* d, uint64_t c) {
            call = c;
            for (int k = 0; k < 3; ++k) {
                key[k] = n[k];
                key[3 + k] = d ? d[k] : 0.0;
            }
            key[6] = d ? 1.0 : 0.0;
        }
        // compared bit for bit, in place (a key built first and memcmp'd waits on store
        // forwarding; see PrepareKey::match)
        bool matches(const double* n, const double* d, uint64_t c) const {
            bool eq = valid && call == c && same_bits(key[6], d ? 1.0 : 0.0);
            for (int k = 0; k < 3; ++k)
                eq = eq && same_bits(key[k], n[k]) && same_bits(key[3 + k], d ? d[k] : 0.0);
            return eq;
        }
    } frame;
    template <int D>
    PrepareMemo<D>& memo() {
        if constexpr (D == 2) return memo2; else return memo3;
    }
    uint64_t lane_runs = 0;  // counts the runs of lane set-ups (take_lane)
    VaryingScratch varying;  // varying_fast.h's cells and gathered sets, allocated when first used
};

// One level of a sample in two steps. stage_level: the kernel's set-up, memoised from the
// previous sample when its inputs repeat; returns the memo slot holding it, plus 2 when the
// slot's set-up is shared but for the normal and the variance must come from the sample's
// normal. finish_level: the impulses and the sum (the value before the level's density
// normalisation). Between the two the next sample may be staged: a new set-up goes to the
// memo's other slot and leaves this one alone, and what samples sharing a set-up differ in
// (position, normal) is given to finish_level. Run in the order stage(i + 1), finish(i)
// (run_stages), the set-up's chain of dependent double operations (the footprint algebra, the
// inverse's division, the square roots) executes while the previous sample's inner loop does
// instead of holding up its own sample's. Either order gives the same values: the memo only
// skips work.
// rest_known: the caller knows that all inputs but F equal those of the previous sample it
// staged on this scratch in this call (a run of uv or solid samples, a surface run whose frame
// repeats); the key's rest is then neither compared nor written.
template <int D>
NOISEPAINT_INLINE int stage_level(const Model& model, const GenSpec& spec, double cell, int level, const double* A,
                                  const double* SG, const double* F, const Frequency<D>& fr, uint64_t call,
                                  Scratch& sc, bool want_var, bool rest_known = false) {
    auto& memo = sc.memo<D>();
    auto& last = memo.slot[memo.last];
    const bool live = memo.valid && memo.call == call;
    rest_known = rest_known && live;
    int match = 0;
    if (rest_known)
        match = last.key.f_matches(F) ? 2 : 0;
    else if (live)
        match = last.key.match(cell, level, A, SG, F, fr, want_var);
    if (match >= 1 && !last.prepared.normal_dependent) {
        // the same set-up but for the normal, which it uses only as st.n (set by finish_level):
        // exactly what prepare_kernel would produce (texels of one triangle with interpolated
        // normals); the surviving variance, as prepare_kernel computes it, from the normal
        if (match == 1) {
            last.key.set_normal(fr.n);
            last.rest = ++memo.rest_stamp;
        }
        return memo.last | (want_var ? 2 : 0);
    }
    if (match == 2) return memo.last;
    memo.last ^= 1;
    auto& next = memo.slot[memo.last];
    // the straight 2D set-ups inlined into the run (no call, no spills of the run's registers
    // around it), the reference out of line
    prepare_kernel<D>(model, spec, cell, level, A, SG, F, fr, want_var, next.prepared);
    next.lanes = 0;  // no longer a lane set-up (take_lane)
    next.generation = ++memo.generation;
    next.key.set_f(F);
    if (!rest_known) ++memo.rest_stamp;  // the rest may be new
    if (next.rest != memo.rest_stamp) {
        next.key.set_rest(cell, level, A, SG, F, fr, want_var);
        next.rest = memo.rest_stamp;
    }
    memo.valid = true;
    memo.call = call;
    return memo.last;
}

// x: the sample; n: its unit normal when the kernel is projected (st.project), else null.
template <int D>
NOISEPAINT_INLINE float finish_level(const Model& model, const Grid& g, int staged, const double* x,
                                     const double* n, uint64_t call, Scratch& sc, float* var_out) {
    auto& slot = sc.memo<D>().slot[staged & 1];
    Prepared<D>& P = slot.prepared;
    if (var_out)
        *var_out = staged & 2 ? static_cast<float>(projected_surviving<D>(P.QE, P.alpha, n)) : P.surviving;
    if (P.zero) return 0.0f;
    for (int k = 0; k < D; ++k) P.st.x[k] = x[k];
    if (n)
        for (int k = 0; k < 3; ++k) P.st.n[k] = static_cast<float>(n[k]);
    float frac[3] = {0, 0, 0};
    gather<D>(model, g, P.st.x, P.st.ext, P.st.inv_cell, P.st.level, call, sc, frac);
    return P.amp * accumulate_dispatch<D>(P.st, sc, frac, slot.generation);
}

template <int D>
inline float eval_level(const Model& model, const Grid& g, const GenSpec& spec, const double* x,
                        double cell, int level, const double* A, const double* SG, const double* F,
                        const Frequency<D>& fr, uint64_t call, Scratch& sc, float* var_out) {
    const int staged = stage_level<D>(model, spec, cell, level, A, SG, F, fr, call, sc, var_out != nullptr);
    return finish_level<D>(model, g, staged, x, fr.project ? fr.n : nullptr, call, sc, var_out);
}

// Samples [begin, end): stage(i) -> int (a stage_level result, or < 0: no sum needed) for
// sample i + 1 before finish(i, staged) for sample i.
template <class Stage, class Finish>
NOISEPAINT_INLINE void run_stages(size_t begin, size_t end, Stage&& stage, Finish&& finish) {
    if (begin >= end) return;
    int cur = stage(begin);
    for (size_t i = begin; i < end; ++i) {
        const int next = i + 1 < end ? stage(i + 1) : -1;
        finish(i, cur);
        cur = next;
    }
}

// Lane j of the scratch's lanes as the set-up of a sample: into the memo's other slot, which
// it returns (as stage_level would), the memo's key marked as not describing it. run, frame:
// what the lane set-ups share besides the footprint (Slot::lanes): a run of samples
// (Scratch::lane_runs) and, in it, the sample's tangent frame (Frame::stamp; 0 for uv, solid).
template <int D>
NOISEPAINT_INLINE int take_lane(const Model& model, const GenSpec& spec, const Frequency<D>& fr, bool want_var,
                                Scratch& sc, int j, uint64_t run, uint64_t frame) {
    auto& memo = sc.memo<D>();
    memo.last ^= 1;
    auto& slot = memo.slot[memo.last];
    const bool known = slot.lanes == run && slot.lanes_frame == frame;
    if constexpr (D == 2)
        unpack_lane_2d(model, spec, fr, want_var, sc.lanes2, j, known, slot.prepared);
    else
        unpack_lane_3d(model, spec, fr, want_var, sc.lanes3, j, known, slot.prepared);
    slot.lanes = run;
    slot.lanes_frame = frame;
    slot.generation = ++memo.generation;
    memo.valid = false;  // stage_level must not match this slot's key
    return memo.last;
}

// Footprints of N entries equal bit for bit (a set-up's reuse).
template <int N>
NOISEPAINT_INLINE bool same_footprint(const double* a, const double* b) {
    bool eq = true;
    for (int k = 0; k < N; ++k) eq = eq && same_bits(a[k], b[k]);
    return eq;
}

}  // namespace noisepaint::gabor

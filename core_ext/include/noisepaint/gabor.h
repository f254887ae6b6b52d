// noisepaint/gabor.h — sparse Gabor convolution noise with exact analytic filtering.
//
// Offers, for one sample at a time (callers parallelise over samples):
//   Model(Params)                    derived constants: kernel width a, support radius R,
//                                    cell sizes, impulse densities, analytic variances
//   eval_uv(model, uv, J, F, var)    2D noise in texture space; J (2x2, uv -> tangent frame)
//                                    pre-distorts the kernel, F (2x2, d uv / d pixel) filters
//   eval_solid(model, x, F, var)     3D noise; F (3x2, d x / d pixel) filters
//   eval_surface(model, x, n, d, F, var)
//                                    2D kernels in the tangent plane at x from a 3D impulse
//                                    process; d is the direction field (or null: isotropic)
//   run_uv, run_solid, run_surface   a run of samples (uv without J): the same values as
//                                    eval_* one by one, faster (see stage_level)
// Every result is normalised by the analytic variance of the unfiltered noise (window
// included): zero mean, unit variance; values lie within about +-5 in practice. `var`, when
// not null, receives the fraction of that variance the filter lets through (1 unfiltered).
// A non-finite input gives NaN; a zero or non-finite footprint gives the unfiltered kernel.
//
// The kernel is  w * phi(q) * cos(2 pi (m . delta) + phase),  delta = x - x_i,
// q = delta^T M delta the envelope's quadratic form, phi(q) = exp(-q), tapered to zero
// between q = ln 20 and ln 100 (fastmath.h).
// Unfiltered, M = pi a^2 G (G = I, or J^T J in uv) and m the frequency vector. Filtering
// multiplies the lobe's spectrum N(f; mu, Sigma_G) by the pixel filter's spectrum
// exp(-2 pi^2 f^T Sigma_f f): with A = Sigma_G^-1 and B = 4 pi^2 Sigma_f,
//   P = A + B,  M = 2 pi^2 P^-1,  m = P^-1 A mu,
//   amplitude *= sqrt(det A / det P) * exp(-1/2 mu^T (A - A P^-1 A) mu).
// This precision form needs no inverse of Sigma_f, so rank-2 footprints of 3D noise are exact.
// ------------------------------------------------------------------------------------------
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "fastmath.h"
#include "hash.h"
#include "linalg.h"

namespace noisepaint::gabor {

constexpr double kPi = 3.141592653589793;
// Samples farther than this many periods from the origin are beyond what double precision
// places within an impulse cell (the bindings reject such coordinates; eval_uv gives NaN where
// a Jacobian's area factor takes a sample there)
constexpr double kMaxPeriods = 1e12;

constexpr int kLanes = 16;  // partial sums in the inner loop: one AVX-512 register of floats

enum class Process : int { Stratified = 0, Poisson = 1 };

struct Params {
    double frequency = 8.0;           // F0, cycles per unit length
    double bandwidth = 1.0;           // octaves (half maximum)
    double orientation = 0.0;         // radians: in the uv plane / from the direction field
    double axis[3] = {1.0, 0.0, 0.0}; // unit 3-vector: solid noise orientation
    double isotropy = 0.0;            // 0 aligned ... 1 uniformly random
    double impulses = 24.0;           // expected impulses inside one kernel's disk (2D noise)
    double impulses_3d = 16.0;        // ... and ball (3D impulse processes: solid, surface)
    int process = 0;                  // Process
    uint64_t seed = 0;
    double filter_sigma = 0.5;        // Gaussian pixel filter std dev, in footprint units
    bool exhaustive = false;          // tests only: 3D sums over every gathered impulse (no candidates)
    bool generic_setups = false;      // tests only: filtered set-ups by prepare_kernel's generic path
                                      // (no lanes, no prepare_framed_2d)
};

struct Grid {
    double cell = 1.0;          // cell edge length
    double inv_cell = 1.0;      // its inverse
    int per_cell = 1;           // stratified: impulses per cell
    double mean_per_cell = 1.0; // Poisson: expected impulses per cell
    double density = 1.0;       // impulses per unit area (2D) or volume (3D)
    double energy = 1.0;        // integral of phi(pi a^2 |x|^2)^2 over R^D
    double norm = 1.0;          // 1 / standard deviation of the unfiltered noise
};

// exact phi(q) in double, for the normalising integrals
inline double phi_exact(double q) {
    if (q >= kQMax) return 0.0;
    const double t = q <= kQTaper ? 0.0 : (q - kQTaper) / (kQMax - kQTaper);
    return std::exp(-q) * (1.0 - t * t * (3.0 - 2.0 * t));
}

// How impulse orientations are drawn: an angle spread around the first basis vector
// (uv, surface with a direction field) or a direction on a spherical cap (solid, and
// isotropic surface noise whose directions are projected to the tangent plane).
enum class Kind : int { Angle = 0, Vector = 1 };

struct GenSpec {
    Kind kind = Kind::Angle;
    float iso = 0.0f;
    float axis[3] = {1, 0, 0}, perp1[3] = {0, 1, 0}, perp2[3] = {0, 0, 1};
};

// Frequency description of one sample: mu_i = F0 * E v_i, v_i from the impulse.
template <int D>
struct Frequency {
    double E[D * 3];
    bool var = false;      // per-impulse frequencies
    bool project = false;  // v_i projected onto the tangent plane where used, weighted by its length^2
    // an isotropic lobe (A = a I) and E = I, as the domain knows (solid, isotropic surface, uv
    // without Jacobian at orientation 0): the filtered frequency maps need no matrix products
    bool plain = false;
    double n[3] = {0, 0, 1};
    double v0[3] = {1, 0, 0};  // the impulse vector when all are alike
};

struct Model {
    Params p;
    double a = 1.0;  // kernel width (1 / length)
    double s = 1.0;  // a^2 / (2 pi): the lobe's frequency variance
    double R5 = 1.0; // the kernel radius of Lagae et al., where the Gaussian falls to 5 %:
                     // impulse densities are counted per disk / ball of this radius
    double R = 1.0;  // support radius, where the tapered kernel reaches zero (1 %)
    double ew2 = 1.0;
    uint64_t seed_k = 0;  // seed_key(seed)
    double cos_o = 1.0, sin_o = 0.0;  // of the orientation angle
    double perp1[3] = {0, 1, 0}, perp2[3] = {0, 0, 1};  // complete the solid axis to a frame
    Grid g2, g3;
    // What the domains would otherwise build again for every sample (and, just written, read
    // back through store-forwarding stalls: 10-15 ns a sample). The lobe A = (s G)^-1 and its
    // covariance SG = s G for G = I: uv without Jacobian (2D), solid and surface (3D).
    double A2[4], SG2[4], A3[9], SG3[9];
    GenSpec spec_angle;        // orientations as angles (uv, surface with a direction field)
    GenSpec spec_solid;        // directions on a cap around the solid axis
    GenSpec spec_surface_iso;  // uniform directions, projected where used (isotropic surface)
    Frequency<2> fr_uv;        // uv without Jacobian
    Frequency<3> fr_solid;

    explicit Model(const Params& params)
        : p(params), seed_k(seed_key(params.seed)), cos_o(std::cos(params.orientation)), sin_o(std::sin(params.orientation)) {
        const double b2 = std::pow(2.0, p.bandwidth);
        a = p.frequency * (b2 - 1.0) / (b2 + 1.0) * std::sqrt(kPi / std::log(2.0));
        s = a * a / (2.0 * kPi);
        R5 = std::sqrt(kQTaper / kPi) / a;
        R = std::sqrt(kQMax / kPi) / a;
        ew2 = p.process == int(Process::Poisson) ? 1.0 / 3.0 : 1.0;
        // Simpson integrals of phi^2: 2D = (1/a^2) int phi(u)^2 du; 3D, with u = t^2,
        // = (2 / (a^3 sqrt(pi))) int 2 t^2 phi(t^2)^2 dt
        const int n = 4000;
        double i2 = 0.0, i3 = 0.0;
        for (int k = 0; k <= n; ++k) {
            const double wgt = (k == 0 || k == n) ? 1.0 : (k % 2 ? 4.0 : 2.0);
            const double u = kQMax * k / n;
            const double t = std::sqrt(kQMax) * k / n;
            const double pu = phi_exact(u), pt = phi_exact(t * t);
            i2 += wgt * pu * pu;
            i3 += wgt * 2.0 * t * t * pt * pt;
        }
        i2 *= kQMax / n / 3.0;
        i3 *= std::sqrt(kQMax) / n / 3.0;
        g2 = make_grid(2, i2 / (a * a));
        g3 = make_grid(3, i3 * 2.0 / (a * a * a * std::sqrt(kPi)));
        // a frame around the solid axis
        const double* o = p.axis;
        double h[3] = {1, 0, 0};
        if (std::fabs(o[0]) > 0.9) { h[0] = 0; h[1] = 1; }
        double d = h[0] * o[0] + h[1] * o[1] + h[2] * o[2];
        for (int k = 0; k < 3; ++k) perp1[k] = h[k] - d * o[k];
        d = std::sqrt(perp1[0] * perp1[0] + perp1[1] * perp1[1] + perp1[2] * perp1[2]);
        for (int k = 0; k < 3; ++k) perp1[k] /= d;
        perp2[0] = o[1] * perp1[2] - o[2] * perp1[1];
        perp2[1] = o[2] * perp1[0] - o[0] * perp1[2];
        perp2[2] = o[0] * perp1[1] - o[1] * perp1[0];
        // the per-domain constants
        for (int k = 0; k < 4; ++k) {
            A2[k] = (k % 3 == 0) ? 1.0 / s : 0.0;
            SG2[k] = (k % 3 == 0) ? s : 0.0;
        }
        for (int k = 0; k < 9; ++k) {
            A3[k] = (k % 4 == 0) ? 1.0 / s : 0.0;
            SG3[k] = (k % 4 == 0) ? s : 0.0;
        }
        spec_angle.kind = Kind::Angle;
        spec_angle.iso = static_cast<float>(p.isotropy);
        spec_solid.kind = Kind::Vector;
        spec_solid.iso = static_cast<float>(p.isotropy);
        for (int k = 0; k < 3; ++k) {
            spec_solid.axis[k] = static_cast<float>(p.axis[k]);
            spec_solid.perp1[k] = static_cast<float>(perp1[k]);
            spec_solid.perp2[k] = static_cast<float>(perp2[k]);
        }
        spec_surface_iso.kind = Kind::Vector;
        spec_surface_iso.iso = 1.0f;
        const float z[3] = {0, 0, 1}, x1[3] = {1, 0, 0}, y1[3] = {0, 1, 0};
        for (int k = 0; k < 3; ++k) {
            spec_surface_iso.axis[k] = z[k];
            spec_surface_iso.perp1[k] = x1[k];
            spec_surface_iso.perp2[k] = y1[k];
        }
        // uv without Jacobian: e1 = (c, s), e2 = (-s, c)
        fr_uv.E[0] = cos_o; fr_uv.E[1] = -sin_o; fr_uv.E[2] = 0.0;
        fr_uv.E[3] = sin_o; fr_uv.E[4] = cos_o; fr_uv.E[5] = 0.0;
        fr_uv.var = p.isotropy > 0.0;
        fr_uv.plain = cos_o == 1.0 && sin_o == 0.0;
        for (int k = 0; k < 9; ++k) fr_solid.E[k] = (k % 4 == 0) ? 1.0 : 0.0;
        fr_solid.var = p.isotropy > 0.0;
        fr_solid.plain = true;
        for (int k = 0; k < 3; ++k) fr_solid.v0[k] = p.axis[k];
    }

    Grid make_grid(int D, double energy) const {
        Grid g;
        const double support = D == 2 ? kPi * R5 * R5 : 4.0 / 3.0 * kPi * R5 * R5 * R5;
        const double impulses = D == 2 ? p.impulses : p.impulses_3d;
        g.density = impulses / support;
        if (p.process == int(Process::Poisson)) {
            g.cell = R5;  // Lagae et al. 2009: cell = kernel radius
            g.mean_per_cell = g.density * std::pow(R5, D);
        } else {
            // one impulse per 8 expected in 2D, per 16 in 3D: cells of about 0.64 R5 either way,
            // so the support spans ~4 cells per axis and the home-cell box (gather) is cheap
            g.per_cell = std::max(1, int(std::lround(impulses / (D == 3 ? 16.0 : 8.0))));
            g.cell = std::pow(g.per_cell / g.density, 1.0 / D);
        }
        g.inv_cell = 1.0 / g.cell;
        g.energy = energy;
        g.norm = 1.0 / std::sqrt(g.density * ew2 * 0.5 * energy);
        return g;
    }
};

// Per-sample evaluation set-up in D dimensions.
template <int D>
struct Setup {
    double x[D];        // sample position
    double cell;        // cell size of this level
    double inv_cell;    // its inverse (gather's, computed with the set-up: one division less a sample)
    int level = 0;
    double ext[D];      // half-extent of the kernel support's bounding box
    float M[D * D];     // envelope quadratic form
    bool var = false;   // per-impulse frequency
    bool project = false;
    bool hasQ = false;
    float n[3] = {0, 0, 1};
    float m[D] = {};         // constant frequency (after filtering)
    float e_half = 0.0f;     // aligned, filtered: the amplitude's exp(-e/2), folded into the envelope's exp
    float LE[D * 3] = {};    // var: m_i = LE v_i
    float QE[9] = {};        // var: amplitude exp(-1/2 v^T QE v)
    float r2 = 0.0f;         // 3D: a bound on the support's squared radius, in cells^2 (support_r2)
    // 3D var kernels with an isotropic lobe a I and E = I (Frequency::plain): LE = f0 I - kappa QE,
    // f0 = F0, kappa = 1 / (F0 a), so the inner loop needs only QE (see accumulate). Set-ups
    // from the lanes write only what the 3D loops read: no LE for plain kernels, no lower
    // triangles of M and QE
    bool plain = false;
    float f0 = 0.0f, kappa = 0.0f;
    GenSpec spec;       // how impulse orientations are drawn
};

// Impulse generation for a batch of slots (a slot = a cell key and an index in that cell).
// One vectorisable loop: jitter in [0, 1)^D, phase in [0, 1), weight, orientation vector.
struct Batch {
    std::vector<uint32_t> key;  // the cell's 32-bit key
    std::vector<uint32_t> j;    // the impulse's index in its cell
    std::vector<float> jit[3], w, ph, v[2];  // v: the two orientation uniforms
    size_t n = 0;
    void resize(size_t count) {
        if (count > key.size()) {
            const size_t cap = std::max<size_t>(256, count + count / 2);
            key.resize(cap);
            j.resize(cap);
            for (auto* vec : {&jit[0], &jit[1], &jit[2], &w, &ph, &v[0], &v[1]}) vec->resize(cap);
        }
        n = count;
    }
};

template <int D>
inline void generate(bool poisson, Batch& b) {
    const int n = static_cast<int>(b.n);
    const uint32_t* __restrict keys = b.key.data();
    const uint32_t* __restrict js = b.j.data();
    float* __restrict p0 = b.jit[0].data();
    float* __restrict p1 = b.jit[1].data();
    float* __restrict p2 = b.jit[2].data();
    float* __restrict w = b.w.data();
    float* __restrict ph = b.ph.data();
    float* __restrict v0 = b.v[0].data();
    float* __restrict v1 = b.v[1].data();
    // three 32-bit draws per impulse: jitter 16 bits per axis, phase 16 bits, sign 1 bit,
    // two orientation uniforms of 15 and 16 bits
#pragma omp simd
    for (int i = 0; i < n; ++i) {
        const uint32_t r1 = hash32(keys[i] + 0x9e3779b9U * (js[i] + 1U));
        const uint32_t r2 = hash32(r1 ^ 0x85ebca6bU);
        const uint32_t r3 = hash32(r2 + 0xc2b2ae35U);
        p0[i] = unit_bits(r1, 16);
        p1[i] = unit_bits(r1 >> 16, 16);
        p2[i] = D == 3 ? unit_bits(r2, 16) : 0.0f;
        ph[i] = unit_bits(r2 >> 16, 16);
        w[i] = (r3 & 1U) ? 1.0f : -1.0f;
        v0[i] = unit_bits(r3 >> 1, 15);  // orientation uniforms, turned into a direction in the
        v1[i] = unit_bits(r3 >> 16, 16); // inner loop (impulse_direction)
    }
    if (poisson) {  // the paper's weights: uniform in [-1, 1]
#pragma omp simd
        for (int i = 0; i < n; ++i) {
            const uint32_t r4 = hash32(keys[i] ^ (0x27d4eb2fU * (js[i] + 1U)));
            w[i] = 2.0f * unit_bits(r4, 24) - 1.0f;
        }
    }
}

// A per-thread, direct-mapped cache of generated cells: coherent samples (neighbouring
// texels or pixels) revisit the same cells, and a hit costs a copy instead of hashing.
// The gathered impulses, and so every result, are the same with or without it.
struct CellCache {
    static constexpr int kSlots = 1024;
    static constexpr int kMax = 16;  // cells with more impulses bypass the cache
    struct Impulse {  // 32 bytes: one cell's impulses share one or two cache lines
        float jit[3], w, ph, u[2], pad;
    };
    struct Entry {
        uint64_t tag = 0, call = 0;  // call 0 is never used: an empty entry never hits
        Impulse imp[kMax];
    };
    std::vector<Entry> entries;
    CellCache() : entries(kSlots) {}
};

// Everything about one sample's kernel but its position: the filtered kernel's quadratic
// form and frequency maps, the support box, the amplitude.
template <int D>
struct Prepared {
    Setup<D> st;
    float amp = 1.0f;
    float surviving = 1.0f;
    bool zero = false;  // filtered to its mean
    // false when nothing here but st.n depends on the normal (filtered isotropic surface kernels,
    // no variance asked for, no large-footprint decision): a new normal then only replaces st.n
    bool normal_dependent = true;
    double QE[9] = {0};   // for the surviving variance of such a kernel under a new normal
    double alpha = 1.0;
};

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
    // sample of a perspective view has one, and writing the rest every time cost 6-9 ns a
    // filtered sample, comparing it as much.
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
    // on store forwarding, 10-20 ns a sample. Bits are compared. Returns 0 (different),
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

// Filtered 3D set-ups of kSetupLanes samples computed together in vector lanes
// (filter_lanes_3d; see run_points_lanes): their footprints in, per lane what the set-up needs.
// In float (filter_lanes_3d says why that suffices): 16 lanes, one AVX-512 register.
constexpr int kSetupLanes = 16;
struct alignas(64) SetupLanes3 {
    float F[6][kSetupLanes];
    float mu[3][kSetupLanes];  // aligned kernels: the frequency direction E v0 (lanes of a surface differ)
    float E[6][kSetupLanes];   // framed kernels: the frame's two columns (rows k: E[k][0], E[k][1])
    float S[6][kSetupLanes];   // F B^-1 F^T, upper triangle (00 01 02 11 12 22)
    float ext[3][kSetupLanes], alpha[kSetupLanes], e[kSetupLanes];
    float M[6][kSetupLanes], QE[6][kSetupLanes], LE[6][kSetupLanes], m[3][kSetupLanes], r2[kSetupLanes];
    int ok[kSetupLanes];
};
// ... and of uv samples without a Jacobian (filter_lanes_2d), in double (16 lanes: two
// independent chains of dependent operations in flight instead of one; standalone, filtered
// uv 102.7 -> 98.4 ms isotropic, 114.8 -> 111.2 aligned, same run)
struct alignas(64) SetupLanes2 {
    double F[4][kSetupLanes];
    double Pinv[3][kSetupLanes];  // P^-1 (00 01 11)
    double ext[2][kSetupLanes], alpha[kSetupLanes], e[kSetupLanes];
    float M[3][kSetupLanes], LE[4][kSetupLanes], QE[3][kSetupLanes], m[2][kSetupLanes], r2[kSetupLanes];
    int ok[kSetupLanes];
};

// Impulses gathered for one sample: positions relative to the home cell in cell units.
// One per worker; cache-line aligned so that two workers' scratches never share a line (the
// memo at its end is written for every sample).
struct alignas(64) Scratch {
    std::vector<float> pos[3], w, ph, v[2];  // v: the two orientation uniforms
    // the cells of the current box, structure of arrays
    struct Cells {
        std::vector<uint64_t> tag;   // identity (cell_key)
        std::vector<uint32_t> key;   // its hash: the seed of the cell's impulses
        std::vector<float> o[3];     // offset from the home cell, in cells
        std::vector<int> count, slot, batch;
        std::vector<uint8_t> cached;
        std::vector<uint64_t> axis[3];  // per-axis terms of the tag
        void resize(size_t n) {
            if (tag.size() >= n) return;
            const size_t cap = n + n / 2;
            tag.resize(cap); key.resize(cap); count.resize(cap); slot.resize(cap); batch.resize(cap);
            cached.resize(cap);
            for (auto& v : o) v.resize(cap);
        }
    } cells;
    Batch batch;
    CellCache cache;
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
    // The cache pays on coherent samples only: it is probed for a while, and left unused
    // while it hits too rarely (random points), then probed again.
    uint32_t probe_left = 8, skip_left = 0, lookups = 0, hits = 0;
    bool cache_on() const { return skip_left == 0; }
    void cache_stats(uint32_t looked, uint32_t hit) {
        if (skip_left > 0) {
            if (--skip_left == 0) probe_left = 8;
            return;
        }
        lookups += looked;
        hits += hit;
        if (--probe_left == 0) {
            if (hits * 4 < lookups) skip_left = 512;
            probe_left = 8;
            lookups = hits = 0;
        }
    }
    uint64_t lane_runs = 0;  // counts the runs of lane set-ups (take_lane)
    size_t n = 0;
    // the gathering the buffers hold, so that coherent samples reuse it
    uint64_t gathered = 0;  // counts gatherings
    uint64_t call = 0;
    int64_t home[3] = {0, 0, 0};
    int lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    int level = 0;
    bool valid = false;

    // unfiltered 2D kernels: the per-impulse parts of q and of the phase, for the gathered set
    // and the kernel set-up they were computed from (see accumulate)
    std::vector<float> ex_g[2], ex_c, ex_tau, ex_m[2];
    uint64_t ex_gathered = 0, ex_setup = 0;
    int ex_dim = 0;
    // filtered 2D kernels with per-impulse orientations: every gathered impulse's direction,
    // for the gathered set they were computed from
    std::vector<float> dir[3];
    std::vector<float> dir2[2];  // cos 2t and sin 2t of the direction (cos t, sin t)
    uint64_t dir_gathered = 0;
    int dir_dim = 0;
    // 3D kernels: the gathered impulses that can lie inside the support of a sample in one
    // sub-cube of the home cell (candidates), with their directions where the kernel has
    // per-impulse ones
    std::vector<float> cd_p[3], cd_w, cd_ph, cd_u[2], cd_a[3];
    uint64_t cd_gathered = 0;
    int cd_sub = -1, cd_n = 0;
    uint32_t cd_r2 = 0;
    bool cd_dirs = false;
    void reserve_candidates(size_t count) {
        for (auto* vec : {&cd_p[0], &cd_p[1], &cd_p[2], &cd_w, &cd_ph, &cd_u[0], &cd_u[1], &cd_a[0], &cd_a[1], &cd_a[2]})
            if (vec->size() < count) vec->resize(count + count / 2);
    }
    // room for count impulses, padded with zero-weight ones to a multiple of kLanes
    void resize(size_t count) {
        const size_t padded = (count + kLanes - 1) / kLanes * kLanes;
        if (padded > w.size()) {
            const size_t cap = std::max<size_t>(256, padded + padded / 2);
            for (auto* vec : {&pos[0], &pos[1], &pos[2], &w, &ph, &v[0], &v[1]}) vec->resize(cap);
        }
        for (size_t i = count; i < padded; ++i) {
            pos[0][i] = pos[1][i] = pos[2][i] = 0.0f;
            w[i] = ph[i] = v[0][i] = v[1][i] = 0.0f;
        }
        n = padded;
    }
};

// Gather the impulses of every cell that the sample's support box touches, positions relative
// to the home cell. Impulse j of cell c goes to slot j * cells + c (stratified), whatever the
// path: generated now, or copied from the cell cache, so the sum never depends on the path.
template <int D>
inline void gather(const Model& model, const Grid& g, const Setup<D>& st, uint64_t call, Scratch& sc,
                   float* frac) {
    int64_t home[3] = {0, 0, 0};
    int lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    const double inv_cell = st.inv_cell;
    for (int k = 0; k < D; ++k) {
        const double u = st.x[k] * inv_cell;
        const double fl = std::floor(u);
        home[k] = static_cast<int64_t>(fl);
        const double f = u - fl;
        frac[k] = static_cast<float>(f);
        const double e = st.ext[k] * inv_cell;
        // The box covering the support from this sample spans floor(f - e) .. floor(f + e):
        // 2e + 1 cells on average; along the axis it changes at f = frac(e), at
        // f = 1 - frac(e) and with the home cell. The box covering it from anywhere in the home
        // cell, floor(-e) .. floor(1 + e), is often hardly larger (e = 1.98 in 2D by default: 5
        // cells against 4.96) and changes only with the home cell, so coherent samples
        // re-gather a third as often. Take it when it costs at most 25 % more cells in 2D (uv
        // with a Jacobian, whose extents vary: its coherent samples 1.1-1.2x faster, random
        // ones 0-5 % slower), 5 % in 3D (whose coherent samples share candidates per sub-cube
        // rather than gathered sets, and gained nothing from wider).
        const int wide_lo = static_cast<int>(std::floor(-e)), wide_hi = static_cast<int>(std::floor(1.0 + e));
        if (wide_hi - wide_lo + 1 <= (D == 2 ? 1.25 : 1.05) * (2.0 * e + 1.0)) {
            lo[k] = wide_lo;
            hi[k] = wide_hi;
        } else {
            lo[k] = static_cast<int>(std::floor(f - e));
            hi[k] = static_cast<int>(std::floor(f + e));
        }
    }
    if (sc.valid && sc.call == call && sc.level == st.level) {
        bool same = true;
        for (int k = 0; k < D; ++k)
            same = same && sc.home[k] == home[k] && sc.lo[k] == lo[k] && sc.hi[k] == hi[k];
        if (same) return;
    }
    sc.valid = true;
    ++sc.gathered;
    sc.call = call;
    sc.level = st.level;
    for (int k = 0; k < 3; ++k) { sc.home[k] = home[k]; sc.lo[k] = lo[k]; sc.hi[k] = hi[k]; }

    // 1. the cells: tags from per-axis terms (one multiply per row, not per cell), then keys
    auto& C = sc.cells;
    const int n0 = hi[0] - lo[0] + 1, n1 = hi[1] - lo[1] + 1, n2 = hi[2] - lo[2] + 1;
    const int nc = n0 * n1 * n2;
    C.resize(static_cast<size_t>(nc));
    const uint64_t mult[3] = {0x9e3779b97f4a7c15ULL, 0xd1b54a32d192ed03ULL, 0xaef17502108ef2d9ULL};
    const int n_axis[3] = {n0, n1, n2};
    for (int k = 0; k < 3; ++k) {
        C.axis[k].resize(static_cast<size_t>(n_axis[k]));
        for (int i = 0; i < n_axis[k]; ++i)
            C.axis[k][i] = static_cast<uint64_t>(D == 3 || k < 2 ? home[k] + lo[k] + i : 0) * mult[k];
    }
    const uint64_t base = static_cast<uint64_t>(static_cast<uint32_t>(st.level)) * 0xbf58476d1ce4e5b9ULL ^ model.seed_k;
    for (int i2 = 0, c = 0; i2 < n2; ++i2)
        for (int i1 = 0; i1 < n1; ++i1) {
            const uint64_t row = C.axis[2][i2] ^ C.axis[1][i1] ^ base;
            for (int i0 = 0; i0 < n0; ++i0, ++c) {
                C.tag[c] = C.axis[0][i0] ^ row;
                C.o[0][c] = float(lo[0] + i0);
                C.o[1][c] = float(lo[1] + i1);
                C.o[2][c] = float(lo[2] + i2);
            }
        }
    {
        const uint64_t* __restrict tag = C.tag.data();
        uint32_t* __restrict key = C.key.data();
#pragma omp simd
        for (int c = 0; c < nc; ++c) key[c] = fold32(tag[c]);
    }
    Batch& b = sc.batch;
    const bool poisson = model.p.process == int(Process::Poisson);
    if (poisson) {
        // the paper's process: a Poisson count per cell (Knuth's product of uniforms, capped
        // far in the tail), impulses cell by cell; no cache
        const double limit = std::exp(-g.mean_per_cell);
        size_t count = 0;
        for (int c = 0; c < nc; ++c) {
            int cnt = 0;
            double prod = unit_double(mix64(C.tag[c] ^ 0x5851f42d4c957f2dULL));
            while (prod > limit && cnt < 4096) {
                ++cnt;
                prod *= unit_double(mix64(C.tag[c] + 0x14057b7ef767814fULL * (cnt + 1)));
            }
            C.count[c] = cnt;
            count += cnt;
        }
        b.resize(count);
        for (int c = 0, at = 0; c < nc; ++c)
            for (int j = 0; j < C.count[c]; ++j, ++at) {
                b.key[at] = C.key[c];
                b.j[at] = static_cast<uint32_t>(j);
            }
        generate<D>(true, b);
        sc.resize(count);
        for (int c = 0, at = 0; c < nc; ++c)
            for (int j = 0; j < C.count[c]; ++j, ++at) {
                for (int k = 0; k < 3; ++k) sc.pos[k][at] = C.o[k][c] + b.jit[k][at];
                for (int k = 0; k < 2; ++k) sc.v[k][at] = b.v[k][at];
                sc.w[at] = b.w[at];
                sc.ph[at] = b.ph[at];
            }
        return;
    }
    const int pc = g.per_cell;
    const size_t count = static_cast<size_t>(nc) * pc;
    sc.resize(count);
    const bool use_cache = sc.cache_on() && pc <= CellCache::kMax;
    if (!use_cache) {
        // 2a. generate every cell now, straight into slot order
        b.resize(count);
        for (int j = 0; j < pc; ++j) {
            uint32_t* __restrict bk = b.key.data() + static_cast<size_t>(j) * nc;
            uint32_t* __restrict bj = b.j.data() + static_cast<size_t>(j) * nc;
            const uint32_t* __restrict key = C.key.data();
#pragma omp simd
            for (int c = 0; c < nc; ++c) {
                bk[c] = key[c];
                bj[c] = static_cast<uint32_t>(j);
            }
        }
        generate<D>(false, b);
        for (int j = 0; j < pc; ++j) {
            const size_t off = static_cast<size_t>(j) * nc;
            for (int k = 0; k < 3; ++k) {
                float* __restrict dst = sc.pos[k].data() + off;
                const float* __restrict jit = b.jit[k].data() + off;
                const float* __restrict o = C.o[k].data();
#pragma omp simd
                for (int c = 0; c < nc; ++c) dst[c] = o[c] + jit[c];
            }
        }
        std::copy_n(b.w.begin(), count, sc.w.begin());
        std::copy_n(b.ph.begin(), count, sc.ph.begin());
        for (int k = 0; k < 2; ++k) std::copy_n(b.v[k].begin(), count, sc.v[k].begin());
        sc.cache_stats(static_cast<uint32_t>(nc), 0);
        return;
    }
    // 2b. look the cells up; generate the missing ones, cell by cell, in one batch
    auto& cache = sc.cache.entries;
    int missing = 0, hits = 0;
    for (int c = 0; c < nc; ++c) {
        C.slot[c] = static_cast<int>(C.key[c] & (CellCache::kSlots - 1));
        const auto& e = cache[C.slot[c]];
        C.cached[c] = e.tag == C.tag[c] && e.call == call;
        if (C.cached[c]) {
            ++hits;
        } else {
            C.batch[c] = missing;
            missing += pc;
        }
    }
    b.resize(static_cast<size_t>(missing));
    for (int c = 0; c < nc; ++c)
        if (!C.cached[c])
            for (int j = 0; j < pc; ++j) {
                b.key[C.batch[c] + j] = C.key[c];
                b.j[C.batch[c] + j] = static_cast<uint32_t>(j);
            }
    generate<D>(false, b);
    // 3. assemble in slot order (hits first read the cache, which is written only after)
    for (int c = 0; c < nc; ++c) {
        if (C.cached[c]) {
            const auto& e = cache[C.slot[c]];
            for (int j = 0; j < pc; ++j) {
                const size_t dst = static_cast<size_t>(j) * nc + c;
                const auto& im = e.imp[j];
                for (int k = 0; k < 3; ++k) sc.pos[k][dst] = C.o[k][c] + im.jit[k];
                sc.w[dst] = im.w;
                sc.ph[dst] = im.ph;
                sc.v[0][dst] = im.u[0];
                sc.v[1][dst] = im.u[1];
            }
        } else {
            const int at = C.batch[c];
            for (int j = 0; j < pc; ++j) {
                const size_t dst = static_cast<size_t>(j) * nc + c;
                for (int k = 0; k < 3; ++k) sc.pos[k][dst] = C.o[k][c] + b.jit[k][at + j];
                sc.w[dst] = b.w[at + j];
                sc.ph[dst] = b.ph[at + j];
                sc.v[0][dst] = b.v[0][at + j];
                sc.v[1][dst] = b.v[1][at + j];
            }
        }
    }
    // 4. remember the new cells (two cells of one box may share a slot: the last one stays)
    for (int c = 0; c < nc; ++c) {
        if (C.cached[c]) continue;
        auto& e = cache[C.slot[c]];
        e.tag = C.tag[c];
        e.call = call;
        const int at = C.batch[c];
        for (int j = 0; j < pc; ++j) {
            auto& im = e.imp[j];
            for (int k = 0; k < 3; ++k) im.jit[k] = b.jit[k][at + j];
            im.w = b.w[at + j];
            im.ph = b.ph[at + j];
            im.u[0] = b.v[0][at + j];
            im.u[1] = b.v[1][at + j];
        }
    }
    sc.cache_stats(static_cast<uint32_t>(nc), static_cast<uint32_t>(hits));
}

// The kLanes partial sums added as a fixed tree (unrolled: a loop here costs 8 % of a sample).
NOISEPAINT_INLINE float lane_sum(float* lane) {
    static_assert(kLanes == 16, "lane_sum adds 16 partial sums");
#pragma omp simd
    for (int l = 0; l < 8; ++l) lane[l] += lane[l + 8];
#pragma omp simd
    for (int l = 0; l < 4; ++l) lane[l] += lane[l + 4];
    lane[0] += lane[2];
    lane[1] += lane[3];
    return lane[0] + lane[1];
}

// Per-sample constants of the inner loop, as floats.
struct Terms {
    float LE[9] = {0}, QE[9] = {0}, n[3] = {0, 0, 1};
    bool angle = true;
    float iso = 0.0f, axis[3] = {1, 0, 0}, perp1[3] = {0, 1, 0}, perp2[3] = {0, 0, 1};

    template <int D>
    explicit Terms(const Setup<D>& st) {
        for (int k = 0; k < D * 3; ++k) LE[k] = st.LE[k];
        for (int k = 0; k < 9; ++k) QE[k] = st.QE[k];
        for (int k = 0; k < 3; ++k) {
            n[k] = st.n[k];
            axis[k] = st.spec.axis[k];
            perp1[k] = st.spec.perp1[k];
            perp2[k] = st.spec.perp2[k];
        }
        angle = st.spec.kind == Kind::Angle;
        iso = st.spec.iso;
    }
};

// An impulse's orientation from its two uniforms: an angle spread around the first basis
// vector, or a direction on a spherical cap (for isotropic surface noise projected onto the
// tangent plane where it is used: kProjectedVariance).
// Of a kind known at compile time (no branch in a vectorised loop); impulse_direction below
// picks the kind at run time.
// Directions do not depend on the normal: isotropic surface ones are projected where they are
// used (kProjectedVariance), so they can be kept while the normal changes.
template <bool Angle>
NOISEPAINT_INLINE void impulse_direction_of_kind(const Terms& T, float u0, float u1, float& a0, float& a1,
                                                 float& a2) {
    if constexpr (Angle) {
        const float y = T.iso * (2.0f * u0 - 1.0f) * 0.25f;
        a0 = cos2pi(y);
        a1 = cos2pi(y - 0.25f);
        a2 = 0.0f;
    } else {
        const float ct = 1.0f - T.iso * u0;
        const float stt = std::sqrt(std::max(0.0f, 1.0f - ct * ct));
        const float cp = stt * cos2pi(u1), sp = stt * cos2pi(u1 - 0.25f);
        a0 = ct * T.axis[0] + cp * T.perp1[0] + sp * T.perp2[0];
        a1 = ct * T.axis[1] + cp * T.perp1[1] + sp * T.perp2[1];
        a2 = ct * T.axis[2] + cp * T.perp1[2] + sp * T.perp2[2];
    }
}

// Isotropic surface noise projects a uniform 3D direction w onto the tangent plane. Where w is
// nearly normal, the direction of its projection Pw swings round for a tiny change of the
// normal — normalised alone it would make the noise jump along curved surfaces. So the kernel
// is weighted by |Pw|^2 = sin^2(angle to the normal): it fades out exactly where its direction
// becomes unstable (continuous, and differentiable), while the direction of Pw stays uniform in
// the plane. The weight is independent of that direction, so the spectrum keeps its ring and
// the filtered variance fraction is unchanged; the variance scales by E[sin^4] = 8/15.
constexpr double kProjectedVariance = 8.0 / 15.0;
// (Applied in the 3D inner loop, accumulate: Var && Plain && Project.)

NOISEPAINT_INLINE void impulse_direction(const Terms& T, float u0, float u1, float& a0, float& a1, float& a2) {
    if (T.angle)
        impulse_direction_of_kind<true>(T, u0, u1, a0, a1, a2);
    else
        impulse_direction_of_kind<false>(T, u0, u1, a0, a1, a2);
}

// Directions of n impulses (n a multiple of kLanes) from their uniforms: one compiled body for
// every use (never inlined), in fixed blocks of kLanes, so a direction has the same bits
// whether it was computed for the whole gathered set or for the packed impulses of a sample.
inline __attribute__((noinline)) void directions_of(const Terms& terms, const float* __restrict u0,
                                             const float* __restrict u1, float* __restrict a0,
                                             float* __restrict a1, float* __restrict a2, int n) {
    const Terms T = terms;  // a local copy: the stores below cannot alias it, so the loop vectorises
    const auto run = [&](auto angle) NOISEPAINT_INLINE_LAMBDA {
        for (int base = 0; base < n; base += kLanes)
#pragma omp simd
            for (int l = 0; l < kLanes; ++l) {
                const int i = base + l;
                float d0, d1, d2;
                impulse_direction_of_kind<decltype(angle)::value>(T, u0[i], u1[i], d0, d1, d2);
                a0[i] = d0;
                a1[i] = d1;
                a2[i] = d2;
            }
    };
    if (T.angle)
        run(std::true_type{});
    else
        run(std::false_type{});
}

// 3D kernels, filtered or not. Of the ~125 impulses gathered from the home cell's box
// only ~31 lie inside one sample's support (a ball of ~1.95 cells). Testing every gathered
// impulse for every sample and packing the inside ones cost more than the terms it saved (two
// thirds of the filtered time went to it). Instead the sample's home cell is cut into
// kSubCells^3 sub-cubes, and the candidates of a sub-cube are the gathered impulses closer to
// it than r (st.r2: a bound on the radius of the support, rounded up to a few bits): every
// impulse inside the support of any sample in the sub-cube with a support no larger. Coherent
// samples share them (about 7 in a row of a 1024^2 grid); the sum runs over the ~45
// candidates, impulses outside the sample's own support adding an exact zero.
// Which impulses are candidates, and in which order, depends only on the gathered set, the
// sub-cube and r2, all functions of the sample: so the value does, whichever sample built them.
constexpr int kSubCells = 4;

// The candidates of the sample's sub-cube (see kSubCells), built unless the scratch holds them,
// padded with zero-weight impulses to a multiple of kLanes; Dirs: with the impulses'
// directions (directions_of on the candidates' uniforms: the same bits as on the whole set).
// Returns the padded count.
template <int D, bool Dirs>
inline int candidates(const Setup<D>& st, Scratch& sc, const float* frac) {
    static_assert(D == 3, "candidates serve 3D kernels");
    int sub = 0;
    float lo[3];
    for (int k = 0; k < 3; ++k) {
        const int c = std::min(kSubCells - 1, static_cast<int>(frac[k] * kSubCells));
        sub = sub * kSubCells + c;
        lo[k] = static_cast<float>(c) * (1.0f / kSubCells);
    }
    uint32_t r2bits;
    std::memcpy(&r2bits, &st.r2, sizeof r2bits);
    if (sc.cd_gathered == sc.gathered && sc.cd_sub == sub && sc.cd_r2 == r2bits && sc.cd_dirs == Dirs)
        return sc.cd_n;
    const int n = static_cast<int>(sc.n);  // a multiple of kLanes
    sc.reserve_candidates(static_cast<size_t>(n) + kLanes);
    const float* __restrict p0 = sc.pos[0].data();
    const float* __restrict p1 = sc.pos[1].data();
    const float* __restrict p2 = sc.pos[2].data();
    const float* __restrict w = sc.w.data();
    const float* __restrict ph = sc.ph.data();
    const float* __restrict u0 = sc.v[0].data();
    const float* __restrict u1 = sc.v[1].data();
    float* __restrict c0 = sc.cd_p[0].data();
    float* __restrict c1 = sc.cd_p[1].data();
    float* __restrict c2 = sc.cd_p[2].data();
    float* __restrict cw = sc.cd_w.data();
    float* __restrict cph = sc.cd_ph.data();
    float* __restrict cu0 = sc.cd_u[0].data();
    float* __restrict cu1 = sc.cd_u[1].data();
    const float l0 = lo[0], l1 = lo[1], l2 = lo[2], side = 1.0f / kSubCells, r2 = st.r2;
    const float h0 = l0 + side, h1 = l1 + side, h2 = l2 + side;
    int m = 0;
#if defined(__AVX512F__)
    const __m512 zero = _mm512_setzero_ps(), vr2 = _mm512_set1_ps(r2);
    // the distance to the sub-cube along an axis: max(lo - p, p - hi, 0)
    const auto gap = [&](__m512 p, float l, float h) NOISEPAINT_INLINE_LAMBDA {
        const __m512 out = _mm512_max_ps(_mm512_sub_ps(_mm512_set1_ps(l), p), _mm512_sub_ps(p, _mm512_set1_ps(h)));
        return _mm512_max_ps(out, zero);
    };
    for (int base = 0; base < n; base += 16) {
        const __m512 x0 = _mm512_loadu_ps(p0 + base), x1 = _mm512_loadu_ps(p1 + base),
                     x2 = _mm512_loadu_ps(p2 + base);
        const __m512 g0 = gap(x0, l0, h0), g1 = gap(x1, l1, h1), g2 = gap(x2, l2, h2);
        const __m512 d2 = _mm512_fmadd_ps(g2, g2, _mm512_fmadd_ps(g1, g1, _mm512_mul_ps(g0, g0)));
        const __mmask16 keep = _mm512_cmp_ps_mask(d2, vr2, _CMP_LT_OQ);
        // compress in registers, then store whole vectors (a compressing store to memory is
        // microcoded and slow on Intel cores); the buffers have kLanes of slack
        _mm512_storeu_ps(c0 + m, _mm512_maskz_compress_ps(keep, x0));
        _mm512_storeu_ps(c1 + m, _mm512_maskz_compress_ps(keep, x1));
        _mm512_storeu_ps(c2 + m, _mm512_maskz_compress_ps(keep, x2));
        _mm512_storeu_ps(cw + m, _mm512_maskz_compress_ps(keep, _mm512_loadu_ps(w + base)));
        _mm512_storeu_ps(cph + m, _mm512_maskz_compress_ps(keep, _mm512_loadu_ps(ph + base)));
        if constexpr (Dirs) {
            _mm512_storeu_ps(cu0 + m, _mm512_maskz_compress_ps(keep, _mm512_loadu_ps(u0 + base)));
            _mm512_storeu_ps(cu1 + m, _mm512_maskz_compress_ps(keep, _mm512_loadu_ps(u1 + base)));
        }
        m += __builtin_popcount(static_cast<unsigned>(keep));
    }
    // the padding as one vector per array (the buffers have kLanes of slack past m)
    for (float* dst : {c0, c1, c2, cw, cph, cu0, cu1}) _mm512_storeu_ps(dst + m, zero);
#else
    for (int i = 0; i < n; ++i) {  // branch-free: always store, advance when kept
        const float g0 = std::max(std::max(l0 - p0[i], p0[i] - h0), 0.0f);
        const float g1 = std::max(std::max(l1 - p1[i], p1[i] - h1), 0.0f);
        const float g2 = std::max(std::max(l2 - p2[i], p2[i] - h2), 0.0f);
        const float d2 = g2 * g2 + (g1 * g1 + g0 * g0);
        c0[m] = p0[i]; c1[m] = p1[i]; c2[m] = p2[i];
        cw[m] = w[i]; cph[m] = ph[i];
        cu0[m] = u0[i]; cu1[m] = u1[i];
        m += d2 < r2 ? 1 : 0;
    }
    for (int i = m; i < m + kLanes; ++i) c0[i] = c1[i] = c2[i] = cw[i] = cph[i] = cu0[i] = cu1[i] = 0.0f;
#endif
    const int padded = (m + kLanes - 1) / kLanes * kLanes;
    if constexpr (Dirs)
        directions_of(Terms(st), cu0, cu1, sc.cd_a[0].data(), sc.cd_a[1].data(), sc.cd_a[2].data(), padded);
    sc.cd_gathered = sc.gathered;
    sc.cd_sub = sub;
    sc.cd_r2 = r2bits;
    sc.cd_dirs = Dirs;
    sc.cd_n = padded;
    return padded;
}

// Filtered 2D kernels with per-impulse orientations (uv): one direct pass over every gathered
// impulse, with the directions of the whole set kept while the set is (they are computed on
// the first sample that gathers it). In 2D about half the gathered impulses lie inside the
// support, and skipping the packing pass costs less than the terms it would save (measured
// 1.17x faster; in 3D, with a quarter inside, packing still pays). For a = (cos t, sin t) the
// filtered amplitude's exponent a^T QE a / 2 = E0 + E1 cos 2t + E2 sin 2t, so the set keeps
// cos 2t and sin 2t too. Impulses outside the support have a zero envelope (fastmath.h).
template <int D>
inline float accumulate_oriented_2d(const Setup<D>& st, Scratch& sc, const float* frac) {
    static_assert(D == 2, "the direct oriented pass is for 2D kernels");
    const int n = static_cast<int>(sc.n);  // a multiple of kLanes
    if (!(sc.dir_gathered == sc.gathered && sc.dir_dim == 2 && sc.dir[0].size() >= static_cast<size_t>(n))) {
        const Terms T(st);
        for (auto* vec : {&sc.dir[0], &sc.dir[1], &sc.dir[2], &sc.dir2[0], &sc.dir2[1]})
            if (vec->size() < static_cast<size_t>(n)) vec->resize(static_cast<size_t>(n) + n / 2);
        directions_of(T, sc.v[0].data(), sc.v[1].data(), sc.dir[0].data(), sc.dir[1].data(), sc.dir[2].data(), n);
        const float* __restrict a0 = sc.dir[0].data();
        const float* __restrict a1 = sc.dir[1].data();
        float* __restrict c2 = sc.dir2[0].data();
        float* __restrict s2 = sc.dir2[1].data();
#pragma omp simd
        for (int i = 0; i < n; ++i) {
            c2[i] = a0[i] * a0[i] - a1[i] * a1[i];
            s2[i] = 2.0f * a0[i] * a1[i];
        }
        sc.dir_gathered = sc.gathered;
        sc.dir_dim = 2;
    }
    // in cell units: q = d^T (cell^2 M) d, phase (cell LE a) . d, d = frac - p
    const float cell = static_cast<float>(st.cell);
    const float M0 = st.M[0] * cell * cell, M1 = 2.0f * st.M[1] * cell * cell, M3 = st.M[3] * cell * cell;
    const float L0 = st.LE[0] * cell, L1 = st.LE[1] * cell, L3 = st.LE[3] * cell, L4 = st.LE[4] * cell;
    const float E0 = 0.25f * (st.QE[0] + st.QE[4]), E1 = 0.25f * (st.QE[0] - st.QE[4]), E2 = 0.5f * st.QE[1];
    const float f0 = frac[0], f1 = frac[1];
    const float* __restrict p0 = sc.pos[0].data();
    const float* __restrict p1 = sc.pos[1].data();
    const float* __restrict w = sc.w.data();
    const float* __restrict ph = sc.ph.data();
    const float* __restrict a0 = sc.dir[0].data();
    const float* __restrict a1 = sc.dir[1].data();
    const float* __restrict c2 = sc.dir2[0].data();
    const float* __restrict s2 = sc.dir2[1].data();
    float lane[kLanes] = {0};
    for (int base = 0; base < n; base += kLanes)
#pragma omp simd
        for (int l = 0; l < kLanes; ++l) {
            const int i = base + l;
            const float dx = f0 - p0[i], dy = f1 - p1[i];
            const float q = (M0 * dx + M1 * dy) * dx + M3 * dy * dy;
            const float t = (L0 * a0[i] + L1 * a1[i]) * dx + (L3 * a0[i] + L4 * a1[i]) * dy + ph[i];
            const float half_e = E0 + E1 * c2[i] + E2 * s2[i];
            lane[l] += w[i] * window_envelope_exp(q, half_e) * cos2pi(t);
        }
    return lane_sum(lane);
}

// The sum over gathered impulses, in kLanes independent partial sums (one vector register)
// added as a fixed tree at the end: vectorised without reassociating anything, so results
// are reproducible. 3D kernels sum over the candidates of the sample's sub-cube (above), 2D ones
// over every gathered impulse.
template <int D, bool Var, bool Project, bool HasQ, bool Plain = false>
inline float accumulate(const Setup<D>& st, Scratch& sc, const float* frac, uint64_t setup_generation) {
    float lane[kLanes] = {0};
    if constexpr (Var && HasQ && D == 2) {
        return accumulate_oriented_2d<D>(st, sc, frac);
    } else if constexpr (D == 3) {
        // 3D kernels, filtered or not: one pass over the candidates of the sample's sub-cube
        // (see kSubCells), in cell units (d = frac - p, q = d^T (cell^2 M) d, phase
        // (cell m) . d + ph). Against the expanded form below over every gathered impulse,
        // unfiltered solid 170 -> 145 ms aligned, 178 -> 158 ms isotropic (standalone, 1024^2
        // grid, same run); filtered kernels had packed the impulses inside their own support
        // first (solid 258 -> 210 ms isotropic, 228 -> 195 ms aligned).
        const int n = candidates<D, Var>(st, sc, frac);
        const float cell = static_cast<float>(st.cell), c2 = cell * cell;
        const float M0 = st.M[0] * c2, M1 = 2.0f * st.M[1] * c2, M2 = 2.0f * st.M[2] * c2;
        const float M4 = st.M[4] * c2, M5 = 2.0f * st.M[5] * c2, M8 = st.M[8] * c2;
        const float f0 = frac[0], f1 = frac[1], f2 = frac[2];
        const float* __restrict p0 = sc.cd_p[0].data();
        const float* __restrict p1 = sc.cd_p[1].data();
        const float* __restrict p2 = sc.cd_p[2].data();
        const float* __restrict w = sc.cd_w.data();
        const float* __restrict ph = sc.cd_ph.data();
        if constexpr (Var && Plain) {
            // LE = f0 I - kappa QE: with v = (QE / 2) b, the frequency (cell units) is
            // cell f0 (b - r v), r = 2 kappa / f0, and the amplitude's exponent e / 2 = b . v
            // (symmetric QE: six entries)
            const float fc = st.f0 * cell, r = 2.0f * st.kappa / st.f0;
            const float E0 = 0.5f * st.QE[0], E1 = 0.5f * st.QE[1], E2 = 0.5f * st.QE[2];
            const float E4 = 0.5f * st.QE[4], E5 = 0.5f * st.QE[5], E8 = 0.5f * st.QE[8];
            const float* __restrict a0 = sc.cd_a[0].data();
            const float* __restrict a1 = sc.cd_a[1].data();
            const float* __restrict a2 = sc.cd_a[2].data();
            for (int base = 0; base < n; base += kLanes)
#pragma omp simd
                for (int l = 0; l < kLanes; ++l) {
                    const int i = base + l;
                    const float dx = f0 - p0[i], dy = f1 - p1[i], dz = f2 - p2[i];
                    const float q = (M0 * dx + M1 * dy + M2 * dz) * dx + (M4 * dy + M5 * dz) * dy + M8 * dz * dz;
                    float b0 = a0[i], b1 = a1[i], b2 = a2[i], wi = w[i];
                    // projected kernels: b projected to the tangent plane and left unnormalised,
                    // the phase and the exponent scaled by 1 / |b| and 1 / |b|^2 at the end, so that
                    // the square root runs beside the products instead of before them. 1 / |b|^2
                    // first, then its root: the exponent (and so the exp) no longer waits for the
                    // root (filtered isotropic surface 222.4 -> 218.2 ms standalone, same run)
                    float inv = 1.0f, inv2 = 1.0f;
                    if constexpr (Project) {
                        const float* nn = st.n;
                        const float dn = b0 * nn[0] + b1 * nn[1] + b2 * nn[2];
                        b0 -= dn * nn[0];
                        b1 -= dn * nn[1];
                        b2 -= dn * nn[2];
                        const float len2 = std::max(b0 * b0 + b1 * b1 + b2 * b2, 1e-30f);
                        inv2 = 1.0f / len2;
                        inv = std::sqrt(inv2);
                        wi *= len2;  // the weight |P w|^2 (kProjectedVariance)
                    }
                    float t, half_e = 0.0f;
                    if constexpr (HasQ) {
                        const float v0 = E0 * b0 + E1 * b1 + E2 * b2;
                        const float v1 = E1 * b0 + E4 * b1 + E5 * b2;
                        const float v2 = E2 * b0 + E5 * b1 + E8 * b2;
                        t = ((b0 - r * v0) * dx + (b1 - r * v1) * dy + (b2 - r * v2) * dz) * (fc * inv) + ph[i];
                        half_e = (b0 * v0 + b1 * v1 + b2 * v2) * inv2;
                    } else {  // unfiltered: QE = 0
                        t = fc * (b0 * dx + b1 * dy + b2 * dz) * inv + ph[i];
                    }
                    lane[l] += wi * window_envelope_exp(q, half_e) * cos2pi(t);  // envelope times exp(-e/2)
                }
        } else if constexpr (Var) {
            static_assert(!Project, "projected kernels are plain (accumulate_dispatch)");
            float L[9], E[9];
            for (int k = 0; k < 9; ++k) {
                L[k] = st.LE[k] * cell;
                E[k] = st.QE[k];
            }
            const float* __restrict a0 = sc.cd_a[0].data();
            const float* __restrict a1 = sc.cd_a[1].data();
            const float* __restrict a2 = sc.cd_a[2].data();
            for (int base = 0; base < n; base += kLanes)
#pragma omp simd
                for (int l = 0; l < kLanes; ++l) {
                    const int i = base + l;
                    const float dx = f0 - p0[i], dy = f1 - p1[i], dz = f2 - p2[i];
                    const float q = (M0 * dx + M1 * dy + M2 * dz) * dx + (M4 * dy + M5 * dz) * dy + M8 * dz * dz;
                    const float b0 = a0[i], b1 = a1[i], b2 = a2[i], wi = w[i];
                    const float t = (L[0] * b0 + L[1] * b1 + L[2] * b2) * dx + (L[3] * b0 + L[4] * b1 + L[5] * b2) * dy +
                                    (L[6] * b0 + L[7] * b1 + L[8] * b2) * dz + ph[i];
                    float e = 0.0f;  // unfiltered: QE = 0
                    if constexpr (HasQ)
                        e = E[0] * b0 * b0 + E[4] * b1 * b1 + E[8] * b2 * b2 +
                            2.0f * (E[1] * b0 * b1 + E[2] * b0 * b2 + E[5] * b1 * b2);
                    lane[l] += wi * window_envelope_exp(q, 0.5f * e) * cos2pi(t);  // envelope times exp(-e/2)
                }
        } else {
            const float m0 = st.m[0] * cell, m1 = st.m[1] * cell, m2 = st.m[2] * cell, e_half = st.e_half;
            for (int base = 0; base < n; base += kLanes)
#pragma omp simd
                for (int l = 0; l < kLanes; ++l) {
                    const int i = base + l;
                    const float dx = f0 - p0[i], dy = f1 - p1[i], dz = f2 - p2[i];
                    const float q = (M0 * dx + M1 * dy + M2 * dz) * dx + (M4 * dy + M5 * dz) * dy + M8 * dz * dz;
                    const float t = m0 * dx + m1 * dy + m2 * dz + ph[i];
                    lane[l] += w[i] * window_envelope_exp(q, e_half) * cos2pi(t);
                }
        }
    } else if constexpr (HasQ) {
        // Aligned, filtered 2D kernels: the footprint, and so M and m, usually changes from sample
        // to sample; one direct pass (in cell units) is cheaper than the expansion below.
        const float cell = static_cast<float>(st.cell);
        const float f0 = frac[0], f1 = frac[1];
        const float M0 = st.M[0] * cell * cell, M1 = 2.0f * st.M[1] * cell * cell, M3 = st.M[3] * cell * cell;
        const float m0 = st.m[0] * cell, m1 = st.m[1] * cell, e_half = st.e_half;
        const int n = static_cast<int>(sc.n);
        const float* __restrict p0 = sc.pos[0].data();
        const float* __restrict p1 = sc.pos[1].data();
        const float* __restrict w = sc.w.data();
        const float* __restrict ph = sc.ph.data();
        for (int base = 0; base < n; base += kLanes)
#pragma omp simd
            for (int l = 0; l < kLanes; ++l) {
                const int i = base + l;
                const float dx = f0 - p0[i], dy = f1 - p1[i];
                const float q = (M0 * dx + M1 * dy) * dx + M3 * dy * dy;
                const float t = m0 * dx + m1 * dy + ph[i];
                lane[l] += w[i] * window_envelope_exp(q, e_half) * cos2pi(t);
            }
    } else {
        // Unfiltered 2D kernels: with p_i the impulse and f the sample in cell units, M' = cell^2 M,
        // m'_i = cell m_i, expand q = f'M'f - 2 f.(M'p_i) + p_i'M'p_i and the phase
        // m'_i.(f - p_i) + ph_i = m'_i.f + tau_i. The per-impulse parts (and, when orientations
        // vary, the impulse's frequency) depend only on the gathered set and the kernel set-up,
        // which coherent samples share: computed once for them, the loop keeps a few operations
        // per impulse. Always this form, so values do not depend on whether they were reused.
        // (In 3D the candidates' direct pass above is faster.)
        static_assert(D == 2 && !Project, "the expanded form serves unprojected 2D kernels");
        const int n = static_cast<int>(sc.n);  // a multiple of kLanes, padded with zero weights
        const float cell = static_cast<float>(st.cell);
        const float M0 = st.M[0] * cell * cell, M1 = st.M[1] * cell * cell, M2 = st.M[2] * cell * cell,
                    M3 = st.M[3] * cell * cell;
        if (sc.ex_gathered != sc.gathered || sc.ex_setup != setup_generation || sc.ex_dim != D ||
            sc.ex_c.size() < static_cast<size_t>(n)) {
            const Terms T(st);
            for (auto* vec : {&sc.ex_g[0], &sc.ex_g[1], &sc.ex_c, &sc.ex_tau, &sc.ex_m[0], &sc.ex_m[1]})
                if (vec->size() < static_cast<size_t>(n)) vec->resize(static_cast<size_t>(n) + n / 2);
            const float* __restrict p0 = sc.pos[0].data();
            const float* __restrict p1 = sc.pos[1].data();
            const float* __restrict ph = sc.ph.data();
            const float* __restrict u0 = sc.v[0].data();
            const float* __restrict u1 = sc.v[1].data();
            float* __restrict g0 = sc.ex_g[0].data();
            float* __restrict g1 = sc.ex_g[1].data();
            float* __restrict cc = sc.ex_c.data();
            float* __restrict tau = sc.ex_tau.data();
            float* __restrict e0 = sc.ex_m[0].data();
            float* __restrict e1 = sc.ex_m[1].data();
            const float mc0 = st.m[0] * cell, mc1 = st.m[1] * cell;
#pragma omp simd
            for (int i = 0; i < n; ++i) {
                const float a = p0[i], b = p1[i];
                const float x0 = M0 * a + M1 * b, x1 = M2 * a + M3 * b;
                g0[i] = -2.0f * x0;
                g1[i] = -2.0f * x1;
                cc[i] = a * x0 + b * x1;
                float m0 = mc0, m1 = mc1;
                if constexpr (Var) {
                    float d0, d1, d2;
                    impulse_direction(T, u0[i], u1[i], d0, d1, d2);
                    const float* LE = T.LE;
                    m0 = cell * (LE[0] * d0 + LE[1] * d1 + LE[2] * d2);
                    m1 = cell * (LE[3] * d0 + LE[4] * d1 + LE[5] * d2);
                }
                e0[i] = m0;
                e1[i] = m1;
                float t = ph[i] - (m0 * a + m1 * b);
                tau[i] = t - std::nearbyint(t);  // keep the phase small: full float precision
            }
            sc.ex_gathered = sc.gathered;
            sc.ex_setup = setup_generation;
            sc.ex_dim = D;
        }
        const float f0 = frac[0], f1 = frac[1];
        const float fMf = M0 * f0 * f0 + 2.0f * M1 * f0 * f1 + M3 * f1 * f1;
        const float* __restrict g0 = sc.ex_g[0].data();
        const float* __restrict g1 = sc.ex_g[1].data();
        const float* __restrict cc = sc.ex_c.data();
        const float* __restrict tau = sc.ex_tau.data();
        const float* __restrict e0 = sc.ex_m[0].data();
        const float* __restrict e1 = sc.ex_m[1].data();
        const float* __restrict w = sc.w.data();
        for (int base = 0; base < n; base += kLanes)
#pragma omp simd
            for (int l = 0; l < kLanes; ++l) {
                const int i = base + l;
                float q = fMf + cc[i] + f0 * g0[i] + f1 * g1[i];
                const float t = tau[i] + f0 * e0[i] + f1 * e1[i];
                q = std::max(q, 0.0f);  // rounding can dip just below zero at the centre
                lane[l] += w[i] * window_envelope(q) * cos2pi(t);
            }
    }
    return lane_sum(lane);
}

template <int D>
inline float accumulate_dispatch(const Setup<D>& st, Scratch& sc, const float* frac, uint64_t setup_generation) {
    if (!st.var) {
        if (st.hasQ) return accumulate<D, false, false, true>(st, sc, frac, setup_generation);
        return accumulate<D, false, false, false>(st, sc, frac, setup_generation);
    }
    if constexpr (D == 3) {
        // isotropic surface kernels: their directions projected to the tangent plane where
        // used; they are plain (E = I)
        if (st.project)
            return st.hasQ ? accumulate<D, true, true, true, true>(st, sc, frac, setup_generation)
                           : accumulate<D, true, true, false, true>(st, sc, frac, setup_generation);
        if (st.plain)
            return st.hasQ ? accumulate<D, true, false, true, true>(st, sc, frac, setup_generation)
                           : accumulate<D, true, false, false, true>(st, sc, frac, setup_generation);
    }
    if (st.hasQ) return accumulate<D, true, false, true>(st, sc, frac, setup_generation);
    return accumulate<D, true, false, false>(st, sc, frac, setup_generation);
}

// Filter algebra for one sample, in D dimensions.
template <int D>
struct Filter {
    double P[D * D], Pinv[D * D], L[D * D], Q[D * D];
    double ext[D];  // half-extents of the support's bounding box
    double alpha = 1.0;
    bool filtered = false;
};

// Half-extent of the support along axis k of a kernel whose frequency precision is P:
// the envelope q = 2 pi^2 d^T P^-1 d reaches kQMax at d_k = sqrt(kQMax P_kk / (2 pi^2)).
constexpr double kExtent2 = kQMax / (2.0 * kPi * kPi);

// r2 rounded up to 4 mantissa bits, so that samples with nearly equal supports share their
// candidates.
NOISEPAINT_INLINE float round_r2(float r2) {
    uint32_t bits;
    std::memcpy(&bits, &r2, sizeof bits);
    bits = (bits + 0x7ffffu) & ~0x7ffffu;
    float out;
    std::memcpy(&out, &bits, sizeof out);
    return out;
}

// A bound on the squared radius of the support whose precision is P (the envelope reaches
// kQMax at d with d^T P^-1 d = kExtent2, so |d|^2 <= kExtent2 lambda_max(P)), in cells^2, with
// lambda_max bounded by the largest absolute row sum, and rounded up to 4 mantissa bits so that
// samples with nearly equal supports share their candidates.
template <int D>
NOISEPAINT_INLINE float support_r2(const double* P, double inv_cell) {
    double lmax = 0.0;
    for (int i = 0; i < D; ++i) {
        double row = 0.0;
        for (int j = 0; j < D; ++j) row += std::fabs(P[i * D + j]);
        lmax = std::max(lmax, row);
    }
    return round_r2(static_cast<float>(1.001 * kExtent2 * lmax * inv_cell * inv_cell));
}

// st.r2 of a 3D set-up: the bound above, or, for the tests' exhaustive sums, a radius no
// impulse lies beyond (every gathered impulse is then a candidate).
NOISEPAINT_INLINE float candidate_r2(const Model& model, const double* P, double inv_cell) {
    return model.p.exhaustive ? std::numeric_limits<float>::infinity() : support_r2<3>(P, inv_cell);
}

// A: inverse frequency covariance of the unfiltered lobe, SG its inverse (the covariance).
// F: D x 2 footprint or null. shrink < 1 weakens the filter (prepare_kernel bounds the work of
// huge footprints with it).
// NeedLQ: also L and Q, which only kernels with per-impulse orientations use.
template <int D, bool NeedLQ>
NOISEPAINT_INLINE void make_filter(const double* A, const double* SG, const double* F, double sigma, double shrink,
                                   Filter<D>& out) {
    for (int k = 0; k < D * D; ++k) out.P[k] = A[k];
    out.filtered = false;
    if (F) {
        bool finite = true, zero = true;
        for (int k = 0; k < D * 2; ++k) {
            finite = finite && std::isfinite(F[k]);
            zero = zero && F[k] == 0.0;
        }
        const double c = 4.0 * kPi * kPi * sigma * sigma * shrink;
        if (finite && !zero && c > 0.0) {  // a zero or non-finite footprint filters nothing
            for (int i = 0; i < D; ++i)
                for (int j = 0; j < D; ++j)
                    out.P[i * D + j] += c * (F[i * 2] * F[j * 2] + F[i * 2 + 1] * F[j * 2 + 1]);
            out.filtered = true;
        }
    }
    for (int k = 0; k < D; ++k) out.ext[k] = std::sqrt(kExtent2 * out.P[k * D + k]);
    if (!out.filtered) {  // the unfiltered kernel: nothing to invert
        for (int k = 0; k < D * D; ++k) {
            out.Pinv[k] = SG[k];
            out.L[k] = (k % (D + 1) == 0) ? 1.0 : 0.0;
            out.Q[k] = 0.0;
        }
        out.alpha = 1.0;
        return;
    }
    const double detP = inverse_sym<D>(out.P, out.Pinv);
    const double detSG = D == 2 ? SG[0] * SG[3] - SG[1] * SG[2]
                                : SG[0] * (SG[4] * SG[8] - SG[5] * SG[7]) - SG[1] * (SG[3] * SG[8] - SG[5] * SG[6]) +
                                      SG[2] * (SG[3] * SG[7] - SG[4] * SG[6]);
    out.alpha = 1.0 / std::sqrt(detSG * detP);  // sqrt(det A / det P), det A = 1 / det SG
    if constexpr (!NeedLQ) return;
    mat_mul<D, D>(out.Pinv, A, out.L);
    double AL[D * D];
    mat_mul<D, D>(A, out.L, AL);
    for (int k = 0; k < D * D; ++k) out.Q[k] = A[k] - AL[k];
}

template <int D>
inline double quad_form3(const double* QE, const double* v) {
    double e = 0.0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) e += v[i] * QE[i * 3 + j] * v[j];
    return e;
}

// exp(-x) I0(x) for x >= 0 (Abramowitz & Stegun 9.8.1-9.8.2, relative error below 2e-7).
inline double bessel_i0e(double x) {
    if (x < 3.75) {
        const double t = (x / 3.75) * (x / 3.75);
        return std::exp(-x) *
               (1.0 + t * (3.5156229 + t * (3.0899424 + t * (1.2067492 + t * (0.2659732 + t * (0.0360768 + t * 0.0045813))))));
    }
    const double u = 3.75 / x;
    return (0.39894228 + u * (0.01328592 + u * (0.00225319 + u * (-0.00157565 + u * (0.00916281 + u * (-0.02057706 +
            u * (0.02635537 + u * (-0.01647633 + u * 0.00392377)))))))) / std::sqrt(x);
}

// Orientations uniform in a plane (t, b): with v = cos(w) t + sin(w) b,
// v^T QE v = m + r cos(2w - phi), and the average over w of alpha exp(-m - r cos(...)) is
// alpha exp(-m) I0(r) — the Bessel term of the filtered variance, exact.
template <int D>
inline double planar_surviving(const double* QE, double alpha, const double* t, const double* b) {
    const double qtt = quad_form3<D>(QE, t), qbb = quad_form3<D>(QE, b);
    double qtb = 0.0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) qtb += 0.5 * (t[i] * b[j] + b[i] * t[j]) * QE[i * 3 + j];
    const double m = 0.5 * (qtt + qbb);
    const double r = std::sqrt(0.25 * (qtt - qbb) * (qtt - qbb) + qtb * qtb);
    return alpha * std::exp(r - m) * bessel_i0e(r);
}

// The same for directions uniform in the tangent plane of the unit normal n (any frame will do).
template <int D>
inline double projected_surviving(const double* QE, double alpha, const double* nn) {
    double t[3] = {1, 0, 0};
    if (std::fabs(nn[0]) > 0.9) { t[0] = 0; t[1] = 1; }
    double d = t[0] * nn[0] + t[1] * nn[1] + t[2] * nn[2];
    for (int k = 0; k < 3; ++k) t[k] -= d * nn[k];
    d = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    for (int k = 0; k < 3; ++k) t[k] /= d;
    const double b[3] = {nn[1] * t[2] - nn[2] * t[1], nn[2] * t[0] - nn[0] * t[2], nn[0] * t[1] - nn[1] * t[0]};
    return planar_surviving<D>(QE, alpha, t, b);
}

// Fraction of variance surviving the filter: alpha * E_v[exp(-mu^T Q mu)], by quadrature
// over the orientation distribution (exact average for aligned kernels; closed form for
// orientations uniform in a plane).
// e_aligned: v0^T QE v0, the exponent of aligned kernels (which need no QE).
template <int D>
inline double surviving_variance(const Filter<D>& flt, const double* QE, double e_aligned, const Frequency<D>& fr,
                                 const GenSpec& spec) {
    if (!flt.filtered) return 1.0;
    if (!fr.var) return flt.alpha * std::exp(-e_aligned);
    double acc = 0.0;
    int count = 0;
    if (fr.project) return projected_surviving<D>(QE, flt.alpha, fr.n);
    if (spec.kind == Kind::Angle && spec.iso >= 1.0) {  // the whole half circle: uniform in the plane
        const double t[3] = {1, 0, 0}, b[3] = {0, 1, 0};
        return planar_surviving<D>(QE, flt.alpha, t, b);
    }
    if (spec.kind == Kind::Angle) {
        const int K = 32;
        for (int k = 0; k < K; ++k) {
            const double y = spec.iso * (2.0 * (k + 0.5) / K - 1.0) * 0.25;
            const double v[3] = {std::cos(2 * kPi * y), std::sin(2 * kPi * y), 0.0};
            acc += std::exp(-quad_form3<D>(QE, v));
            ++count;
        }
    } else {  // Fibonacci points on the cap
        const int K = 64;
        for (int k = 0; k < K; ++k) {
            const double ct = 1.0 - spec.iso * (k + 0.5) / K;
            const double stt = std::sqrt(std::max(0.0, 1.0 - ct * ct));
            const double ph = 2.399963229728653 * k;
            double v[3];
            for (int c = 0; c < 3; ++c)
                v[c] = ct * spec.axis[c] + stt * (std::cos(ph) * spec.perp1[c] + std::sin(ph) * spec.perp2[c]);
            acc += std::exp(-quad_form3<D>(QE, v));
            ++count;
        }
    }
    return flt.alpha * acc / count;
}

// surviving_variance of a filtered kernel with per-impulse orientations that is known only by
// its amplitude alpha and its QE (the set-ups on named scalars and in lanes keep no Filter).
template <int D>
inline double surviving_variance_oriented(double alpha, const double* QE, const Frequency<D>& fr,
                                          const GenSpec& spec) {
    Filter<D> vf;  // what surviving_variance reads of a filter
    vf.filtered = true;
    vf.alpha = alpha;
    return surviving_variance<D>(vf, QE, 0.0, fr, spec);
}

// The one frequency of aligned kernels, mu = E v0, and A mu.
template <int D>
NOISEPAINT_INLINE void aligned_frequency(const Frequency<D>& fr, const double* A, double* mu, double* Amu) {
    for (int k = 0; k < D; ++k) {
        double acc = 0.0;
        for (int j = 0; j < 3; ++j) acc += fr.E[k * 3 + j] * fr.v0[j];
        mu[k] = acc;
    }
    for (int i = 0; i < D; ++i) {
        double acc = 0.0;
        for (int k = 0; k < D; ++k) acc += A[i * D + k] * mu[k];
        Amu[i] = acc;
    }
}

// What both set-ups below write alike once their filter is known: the sample's grid, the
// envelope form, normal and flags, and the amplitude alpha. Aligned filtered kernels' further
// factor exp(-e/2) goes to the inner loop as e/2, added to the envelope's exponent: one add an
// impulse instead of a scalar exp at the end of the set-up's dependency chain (filtered aligned
// uv 139 -> 125 ms, standalone, same run).
template <int D>
NOISEPAINT_INLINE void finish_setup(const GenSpec& spec, double cell, double inv_cell, int level,
                                    const Frequency<D>& fr, const double* Pinv, double alpha, bool filtered,
                                    double e_aligned, Prepared<D>& out) {
    Setup<D>& st = out.st;
    st.spec = spec;
    st.cell = cell;
    st.inv_cell = inv_cell;
    st.level = level;
    for (int k = 0; k < D * D; ++k) st.M[k] = static_cast<float>(2.0 * kPi * kPi * Pinv[k]);
    for (int k = 0; k < 3; ++k) st.n[k] = static_cast<float>(fr.n[k]);
    st.var = fr.var;
    st.project = fr.project;
    st.hasQ = filtered;
    out.zero = false;
    out.alpha = alpha;
    st.e_half = static_cast<float>(0.5 * e_aligned);
    out.amp = static_cast<float>(alpha);
}

// What the 3D inner loop needs of a plain var kernel (Setup::plain): LE = F0 I - QE / (F0 a).
NOISEPAINT_INLINE void set_plain(Setup<3>& st, const Frequency<3>& fr, double F0, double a) {
    st.plain = fr.var && fr.plain;
    st.f0 = static_cast<float>(F0);
    st.kappa = static_cast<float>(1.0 / (F0 * a));
}

// The footprint algebra of the 2D straight set-ups below, on named scalars: P = A + c F F^T,
// its inverse, the amplitude alpha, the support's half-extents (to st.ext) and inv_cell.
// The footprint checks are folded into the results: a zero footprint has no diagonal increment,
// a non-finite one fails the size test (written to fail on NaN). Returns false, for the generic
// path, which tests them itself, when the footprint is zero, non-finite or huge.
struct Filter2 {
    double q00, q01, q10, q11;  // P^-1
    double alpha, inv_cell;
};
NOISEPAINT_INLINE bool filter_2d(const Model& model, double cell, const double* A, const double* SG, const double* F,
                                 Setup<2>& st, Filter2& flt) {
    const double sigma = model.p.filter_sigma;
    const double c = 4.0 * kPi * kPi * sigma * sigma * 1.0;
    const double i00 = F[0] * F[0] + F[1] * F[1], i01 = F[0] * F[2] + F[1] * F[3], i11 = F[2] * F[2] + F[3] * F[3];
    if (!(c > 0.0) || (i00 == 0.0 && i11 == 0.0)) return false;
    const double p00 = A[0] + c * i00, p01 = A[1] + c * i01, p10 = A[2] + c * i01, p11 = A[3] + c * i11;
    const double detP = p00 * p11 - p01 * p10;
    const double inv = 1.0 / detP;
    flt.q00 = p11 * inv;
    flt.q01 = -p01 * inv;
    flt.q10 = -p10 * inv;
    flt.q11 = p00 * inv;
    flt.alpha = 1.0 / std::sqrt((SG[0] * SG[3] - SG[1] * SG[2]) * detP);
    flt.inv_cell = 1.0 / cell;
    st.ext[0] = std::sqrt(kExtent2 * p00);
    st.ext[1] = std::sqrt(kExtent2 * p11);
    const double cells = (2.0 * st.ext[0] * flt.inv_cell + 1.0) * (2.0 * st.ext[1] * flt.inv_cell + 1.0);
    return cells <= 1024.0 && flt.alpha >= 1e-10;
}

// prepare_filtered_fast for aligned uv kernels outside the lanes (uv with a Jacobian): the same
// expressions on named scalars (filter_2d), without make_filter's arrays and loops (standalone,
// filtered aligned uv 118.6 -> 112.6 ms, when it served plain uv).
NOISEPAINT_INLINE bool prepare_aligned_2d(const Model& model, const GenSpec& spec, double cell, int level,
                                          const double* A, const double* SG, const double* F, const Frequency<2>& fr,
                                          bool want_var, Prepared<2>& out) {
    Setup<2>& st = out.st;
    Filter2 flt;
    if (!filter_2d(model, cell, A, SG, F, st, flt)) return false;
    double mu[2], Amu[2];
    aligned_frequency<2>(fr, A, mu, Amu);
    const double F0 = model.p.frequency;
    const double m0 = flt.q00 * Amu[0] + flt.q01 * Amu[1], m1 = flt.q10 * Amu[0] + flt.q11 * Amu[1];
    st.m[0] = static_cast<float>(F0 * m0);
    st.m[1] = static_cast<float>(F0 * m1);
    const double e_aligned = F0 * F0 * std::max(Amu[0] * (mu[0] - m0) + Amu[1] * (mu[1] - m1), 0.0);
    const double Pinv[4] = {flt.q00, flt.q01, flt.q10, flt.q11};
    finish_setup<2>(spec, cell, flt.inv_cell, level, fr, Pinv, flt.alpha, true, e_aligned, out);
    out.normal_dependent = true;
    out.surviving = static_cast<float>(want_var ? flt.alpha * std::exp(-e_aligned) : 1.0);
    return true;
}

// prepare_kernel for framed 2D kernels with per-impulse orientations outside the lanes (uv with
// a Jacobian and isotropy > 0: lobe A and frame E from J), on named scalars: L = P^-1 A,
// Q = A - A L, LE = L E and QE = F0^2 E^T Q E, the generic path's sums in its order (E's third
// column is zero), bit-identical to it. Module, 1 thread, best of 5, three rounds: isotropic
// uv+J filtered 408.6 -> 380.1 ms on a 1024^2 grid, 187.5 -> 181.1 ms on 200 000 random points.
NOISEPAINT_INLINE bool prepare_framed_2d(const Model& model, const GenSpec& spec, double cell, int level,
                                         const double* A, const double* SG, const double* F, const Frequency<2>& fr,
                                         bool want_var, Prepared<2>& out) {
    Setup<2>& st = out.st;
    Filter2 flt;
    if (!filter_2d(model, cell, A, SG, F, st, flt)) return false;
    const double F0 = model.p.frequency, F02 = F0 * F0;
    const double l00 = flt.q00 * A[0] + flt.q01 * A[2], l01 = flt.q00 * A[1] + flt.q01 * A[3];
    const double l10 = flt.q10 * A[0] + flt.q11 * A[2], l11 = flt.q10 * A[1] + flt.q11 * A[3];
    const double Q00 = A[0] - (A[0] * l00 + A[1] * l10), Q01 = A[1] - (A[0] * l01 + A[1] * l11);
    const double Q10 = A[2] - (A[2] * l00 + A[3] * l10), Q11 = A[3] - (A[2] * l01 + A[3] * l11);
    const double E00 = fr.E[0], E01 = fr.E[1], E10 = fr.E[3], E11 = fr.E[4];
    st.LE[0] = static_cast<float>(F0 * (l00 * E00 + l01 * E10));
    st.LE[1] = static_cast<float>(F0 * (l00 * E01 + l01 * E11));
    st.LE[3] = static_cast<float>(F0 * (l10 * E00 + l11 * E10));
    st.LE[4] = static_cast<float>(F0 * (l10 * E01 + l11 * E11));
    st.LE[2] = st.LE[5] = 0.0f;
    const double t00 = Q00 * E00 + Q01 * E10, t01 = Q00 * E01 + Q01 * E11;  // Q E
    const double t10 = Q10 * E00 + Q11 * E10, t11 = Q10 * E01 + Q11 * E11;
    const double QE[9] = {F02 * (E00 * t00 + E10 * t10), F02 * (E00 * t01 + E10 * t11), 0.0,
                          F02 * (E01 * t00 + E11 * t10), F02 * (E01 * t01 + E11 * t11), 0.0,
                          0.0, 0.0, 0.0};
    for (int k = 0; k < 9; ++k) {
        out.QE[k] = QE[k];
        st.QE[k] = static_cast<float>(QE[k]);
    }
    const double Pinv[4] = {flt.q00, flt.q01, flt.q10, flt.q11};
    finish_setup<2>(spec, cell, flt.inv_cell, level, fr, Pinv, flt.alpha, true, 0.0, out);
    out.normal_dependent = !fr.project;
    double surviving = 1.0;
    if (want_var) surviving = surviving_variance_oriented<2>(flt.alpha, QE, fr, spec);
    out.surviving = static_cast<float>(surviving);
    return true;
}

// prepare_kernel's common case written out, for the set-ups that do not come from the lanes
// (run_points_lanes, run_surface_lanes): aligned 2D kernels (uv with a Jacobian: its levels)
// with a footprint that filters and stays of moderate size (prepare_aligned_2d, the same
// expressions as the generic path, bit-identical to it). Returns false, having decided
// nothing, when the generic path must handle the sample.
template <int D>
NOISEPAINT_INLINE bool prepare_filtered_fast(const Model& model, const GenSpec& spec, double cell, int level,
                                             const double* A, const double* SG, const double* F,
                                             const Frequency<D>& fr, bool want_var, Prepared<D>& out) {
    if constexpr (D == 2) {
        if (F && !fr.var) return prepare_aligned_2d(model, spec, cell, level, A, SG, F, fr, want_var, out);
        if (F && !fr.plain && !model.p.generic_setups)
            return prepare_framed_2d(model, spec, cell, level, A, SG, F, fr, want_var, out);
    }
    return false;
}

template <int D>
inline void prepare_kernel(const Model& model, const GenSpec& spec, double cell, int level, const double* A,
                           const double* SG, const double* F, const Frequency<D>& fr, bool want_var,
                           Prepared<D>& out) {
    if (prepare_filtered_fast<D>(model, spec, cell, level, A, SG, F, fr, want_var, out)) return;
    const double sigma = model.p.filter_sigma;
    const double F0 = model.p.frequency;
    Setup<D>& st = out.st;
    Filter<D> flt;
    double LE[D * 3], QE[9] = {0};
    double cells = 1.0;
    const double inv_cell = 1.0 / cell;
    // aligned kernels need only their one frequency mu = E v0 through the filter:
    // m = F0 L mu = F0 Pinv (A mu) and e = F0^2 mu^T Q mu = F0^2 (mu.(A mu) - (A mu).m / F0)
    double mu[D], Amu[D], mf[D], e_aligned = 0.0;
    if (!fr.var) aligned_frequency<D>(fr, A, mu, Amu);
    // per-impulse orientations with an isotropic lobe (A = a I) and E = I (fr.plain): L = a P^-1
    // and Q = a I - a^2 P^-1, so the frequency maps need no products
    const bool plain_var = fr.var && fr.plain;
    const auto prepare = [&](double shrink) NOISEPAINT_INLINE_LAMBDA {
        if (fr.var && !plain_var)
            make_filter<D, true>(A, SG, F, sigma, shrink, flt);
        else
            make_filter<D, false>(A, SG, F, sigma, shrink, flt);
        cells = 1.0;
        for (int k = 0; k < D; ++k) {
            st.ext[k] = flt.ext[k];
            cells *= 2.0 * st.ext[k] * inv_cell + 1.0;
        }
        if (!fr.var) {
            if (!flt.filtered) {
                for (int k = 0; k < D; ++k) mf[k] = F0 * mu[k];
                e_aligned = 0.0;
                return;
            }
            double e = 0.0;
            for (int i = 0; i < D; ++i) {
                double acc = 0.0;
                for (int k = 0; k < D; ++k) acc += flt.Pinv[i * D + k] * Amu[k];
                mf[i] = F0 * acc;
                e += Amu[i] * (mu[i] - acc);
            }
            e_aligned = F0 * F0 * std::max(e, 0.0);
            return;
        }
        if (!flt.filtered) {
            for (int k = 0; k < D * 3; ++k) LE[k] = fr.E[k];
            return;
        }
        if (plain_var) {
            const double a = A[0];
            for (int i = 0; i < D; ++i)
                for (int j = 0; j < D; ++j) {
                    LE[i * 3 + j] = a * flt.Pinv[i * D + j];
                    QE[i * 3 + j] = F0 * F0 * ((i == j ? a : 0.0) - a * a * flt.Pinv[i * D + j]);
                }
            if constexpr (D == 2) LE[2] = LE[5] = 0.0;  // uv directions have no third component
            return;
        }
        // frequency maps: m_i = F0 L E v_i, amplitude exp(-1/2 v^T (F0^2 E^T Q E) v)
        mat_mul<D, 3>(flt.L, fr.E, LE);
        double QEt[D * 3];
        mat_mul<D, 3>(flt.Q, fr.E, QEt);
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) {
                double sacc = 0.0;
                for (int k = 0; k < D; ++k) sacc += fr.E[k * 3 + i] * QEt[k * 3 + j];
                QE[i * 3 + j] = F0 * F0 * sacc;
            }
    };
    prepare(1.0);
    double surviving = 1.0;
    const double max_cells = D == 2 ? 1024.0 : 4096.0;
    // The quadrature over orientations costs dozens of exp: it decides what to do only when the
    // footprint is very large (alpha bounds it from above), and is otherwise computed only when
    // asked for, so that asking never changes a value.
    // what below depends on the normal besides st.n: the unfiltered form's expansion (keyed by
    // the set-up's generation), the large-footprint decisions; the surviving variance of
    // projected kernels is recomputed from QE and alpha (eval_level)
    out.normal_dependent = !fr.project;
    if (flt.filtered && (cells > max_cells || flt.alpha < 1e-10)) {
        out.normal_dependent = true;
        surviving = surviving_variance<D>(flt, QE, e_aligned, fr, spec);
        // filtered to its mean: nothing left worth summing (std < 1e-5), or a footprint so
        // large that its support box would span too many cells while less than 1 % of the
        // standard deviation survives
        if (surviving < 1e-10 || (cells > max_cells && surviving < 1e-4)) {
            out.zero = true;
            out.surviving = static_cast<float>(surviving);
            return;
        }
        // otherwise bound the work by shrinking the filter (under-filtering) until it fits
        double shrink = 1.0;
        for (int attempt = 0; attempt < 40 && cells > max_cells; ++attempt) {
            shrink *= 0.5;
            prepare(shrink);
        }
        if (shrink < 1.0) surviving = surviving_variance<D>(flt, QE, e_aligned, fr, spec);
    } else if (flt.filtered && want_var) {
        surviving = surviving_variance<D>(flt, QE, e_aligned, fr, spec);
    }
    out.surviving = static_cast<float>(surviving);
    for (int k = 0; k < 9; ++k) out.QE[k] = QE[k];
    if constexpr (D == 3) st.r2 = candidate_r2(model, flt.P, inv_cell);
    if (fr.var) {
        for (int k = 0; k < D * 3; ++k) st.LE[k] = static_cast<float>(F0 * LE[k]);
        for (int k = 0; k < 9; ++k) st.QE[k] = static_cast<float>(QE[k]);
    } else {
        for (int k = 0; k < D; ++k) st.m[k] = static_cast<float>(mf[k]);
    }
    finish_setup<D>(spec, cell, inv_cell, level, fr, flt.Pinv, flt.alpha, flt.filtered, e_aligned, out);
    if constexpr (D == 3) set_plain(st, fr, F0, A[0]);
}

// Filtered 3D set-ups in vector lanes. The 3D lobe is isotropic (A = a I, model.A3), so with
// c = 4 pi^2 sigma^2 and the footprint F (3 x 2), P = a I + c F F^T is a rank-2 update of a I
// and everything follows from the 2 x 2 matrix B = I + (c / a) F^T F:
//   P^-1 = (I - (c / a) S) / a with S = F B^-1 F^T,  det P = a^3 det B,  alpha = 1 / sqrt(det B);
//   the filtered frequency maps L = a P^-1 = I - (c / a) S and Q = a I - a^2 P^-1 = c S
//   (per-impulse orientations, E = I); for aligned kernels along mu, m = F0 (mu - (c / a) S mu)
//   and e = F0^2 c mu^T S mu;
//   lambda_max(P) = a + c lambda_max(F^T F) <= a + c (max(g00, g11) + |g01|) for the candidates.
// One loop over the lanes, vectorised, in float (16 lanes): no 3 x 3 inverse, and against 8
// lanes in double, standalone, filtered, 1024^2 grid, same run: solid 182.0 -> 172.2 ms,
// surface along a direction field 177.2 -> 167.4, isotropic surface 213.1 -> 210.7.
// Float suffices: against the generic set-ups in double, values with footprints from 5e-4 to
// 50 periods differ by at most 1.3e-6 (test_lane_setups_match_the_generic_ones). For the
// largest footprints the lanes accept (cells <= 4096: the support up to ~40-fold wider along
// an axis), cancellation in I - (c / a) S costs the envelope's form up to ~3e-3 relative along
// the most filtered direction, but there the envelope is wide and the kernel's amplitude
// 1 / sqrt(det B) below 1/30: the values do not show it (bounding the footprints so that the
// form kept 1e-6 moved no value by more than 5e-7). The extents are rounded up by 2^-20 so
// that the box holds the exact support. Every lane is computed alike whatever the others hold,
// and every filtered solid sample that the lanes accept takes them, so values do not depend on
// how samples are grouped. ok: the footprint filters (non-zero in float), is finite and of
// moderate size (the checks written to fail on NaN); otherwise the generic prepare_kernel
// decides (zero, tiny or non-finite footprints, huge ones).
// Kind: kAlignedLanes (one frequency mu per lane), kPlainLanes (per-impulse orientations, E = I)
// or kFramedLanes (per-impulse angles in a per-lane frame E, 3 x 2: a surface's direction field
// with some isotropy; LE = F0 (I - (c / a) S) E, QE = F0^2 c E^T S E, 2 x 2).
constexpr int kAlignedLanes = 0, kPlainLanes = 1, kFramedLanes = 2;
template <int Kind>
__attribute__((noinline)) void filter_lanes_3d(const Model& model, SetupLanes3& o) {
    const double cd = 4.0 * kPi * kPi * model.p.filter_sigma * model.p.filter_sigma;
    const float c = static_cast<float>(cd), a = static_cast<float>(model.A3[0]);
    const float u = static_cast<float>(cd * model.SG3[0]), inv_cell = static_cast<float>(model.g3.inv_cell);
    const float F0 = static_cast<float>(model.p.frequency);
    const float m2 = static_cast<float>(2.0 * kPi * kPi * model.SG3[0]);
    const float q = static_cast<float>(model.p.frequency * model.p.frequency * cd);
    const float ex = static_cast<float>(kExtent2), up = 1.0f + 0x1p-20f;
    const float r2_scale = static_cast<float>(1.001 * kExtent2 * model.g3.inv_cell * model.g3.inv_cell);
    const int positive = cd > 0.0;
#pragma omp simd
    for (int l = 0; l < kSetupLanes; ++l) {
        const float f0 = o.F[0][l], f1 = o.F[1][l], f2 = o.F[2][l], f3 = o.F[3][l], f4 = o.F[4][l], f5 = o.F[5][l];
        const float g00 = f0 * f0 + f2 * f2 + f4 * f4, g01 = f0 * f1 + f2 * f3 + f4 * f5;
        const float g11 = f1 * f1 + f3 * f3 + f5 * f5;
        const float b00 = 1.0f + u * g00, b01 = u * g01, b11 = 1.0f + u * g11;
        const float detB = b00 * b11 - b01 * b01;
        const float alpha = 1.0f / std::sqrt(detB);
        const float e0 = std::sqrt(ex * (a + c * (f0 * f0 + f1 * f1))) * up;
        const float e1 = std::sqrt(ex * (a + c * (f2 * f2 + f3 * f3))) * up;
        const float e2 = std::sqrt(ex * (a + c * (f4 * f4 + f5 * f5))) * up;
        const float cells = (2.0f * e0 * inv_cell + 1.0f) * (2.0f * e1 * inv_cell + 1.0f) * (2.0f * e2 * inv_cell + 1.0f);
        o.ok[l] = positive & static_cast<int>(g00 != 0.0f || g11 != 0.0f) & static_cast<int>(cells <= 4096.0f) &
                  static_cast<int>(alpha >= 1e-10f);
        o.ext[0][l] = e0;
        o.ext[1][l] = e1;
        o.ext[2][l] = e2;
        o.alpha[l] = alpha;
        o.r2[l] = r2_scale * (a + c * (std::max(g00, g11) + std::fabs(g01)));
        const float inv_det = alpha * alpha;
        const float k00 = (f0 * b11 - f1 * b01) * inv_det, k01 = (f1 * b00 - f0 * b01) * inv_det;
        const float k10 = (f2 * b11 - f3 * b01) * inv_det, k11 = (f3 * b00 - f2 * b01) * inv_det;
        const float k20 = (f4 * b11 - f5 * b01) * inv_det, k21 = (f5 * b00 - f4 * b01) * inv_det;
        const float S[6] = {k00 * f0 + k01 * f1, k00 * f2 + k01 * f3, k00 * f4 + k01 * f5,
                            k10 * f2 + k11 * f3, k10 * f4 + k11 * f5, k20 * f4 + k21 * f5};
        const float diag[6] = {1, 0, 0, 1, 0, 1};
        for (int k = 0; k < 6; ++k) {
            o.S[k][l] = S[k];
            o.M[k][l] = m2 * (diag[k] - u * S[k]);
        }
        if constexpr (Kind == kPlainLanes) {  // the inner loop needs QE alone (Setup::plain)
            for (int k = 0; k < 6; ++k) o.QE[k][l] = q * S[k];
        } else if constexpr (Kind == kFramedLanes) {
            // the frame's columns x = E[:, 0], y = E[:, 1] and S x, S y
            const float x0 = o.E[0][l], y0 = o.E[1][l], x1 = o.E[2][l], y1 = o.E[3][l];
            const float x2 = o.E[4][l], y2 = o.E[5][l];
            const float sx0 = S[0] * x0 + S[1] * x1 + S[2] * x2, sy0 = S[0] * y0 + S[1] * y1 + S[2] * y2;
            const float sx1 = S[1] * x0 + S[3] * x1 + S[4] * x2, sy1 = S[1] * y0 + S[3] * y1 + S[4] * y2;
            const float sx2 = S[2] * x0 + S[4] * x1 + S[5] * x2, sy2 = S[2] * y0 + S[4] * y1 + S[5] * y2;
            o.LE[0][l] = F0 * (x0 - u * sx0);
            o.LE[1][l] = F0 * (y0 - u * sy0);
            o.LE[2][l] = F0 * (x1 - u * sx1);
            o.LE[3][l] = F0 * (y1 - u * sy1);
            o.LE[4][l] = F0 * (x2 - u * sx2);
            o.LE[5][l] = F0 * (y2 - u * sy2);
            o.QE[0][l] = q * (x0 * sx0 + x1 * sx1 + x2 * sx2);
            o.QE[1][l] = q * (x0 * sy0 + x1 * sy1 + x2 * sy2);
            o.QE[2][l] = q * (y0 * sy0 + y1 * sy1 + y2 * sy2);
        } else {
            const float u0 = o.mu[0][l], u1 = o.mu[1][l], u2 = o.mu[2][l];
            const float s0 = S[0] * u0 + S[1] * u1 + S[2] * u2;
            const float s1 = S[1] * u0 + S[3] * u1 + S[4] * u2;
            const float s2 = S[2] * u0 + S[4] * u1 + S[5] * u2;
            o.m[0][l] = F0 * (u0 - u * s0);
            o.m[1][l] = F0 * (u1 - u * s1);
            o.m[2][l] = F0 * (u2 - u * s2);
            o.e[l] = q * std::max(u0 * s0 + u1 * s1 + u2 * s2, 0.0f);
        }
    }
}

// Lane l of filter_lanes_3d as a set-up, as prepare_kernel writes one, in three parts: what
// every lane set-up of a run and frame shares (unpack_shared_3d, out of line: a set-up that
// holds it already is not rewritten, see take_lane), what the lane's footprint changes
// (unpack_lane_3d, inlined into the run), and the surviving variance when asked for
// (lane_surviving_3d, out of line). Written in one piece, out of line, the unpacking had cost
// 14-18 ns a sample (standalone, filtered isotropic surface, 1024^2 grid).
constexpr int kUpper3[6] = {0, 1, 2, 4, 5, 8};  // the entries the 3D inner loop reads of M and QE

__attribute__((noinline)) inline void unpack_shared_3d(const Model& model, const GenSpec& spec,
                                                       const Frequency<3>& fr, Prepared<3>& out) {
    Setup<3>& st = out.st;
    st.spec = spec;
    st.cell = model.g3.cell;
    st.inv_cell = model.g3.inv_cell;
    st.level = 0;
    for (int k = 0; k < 3; ++k) st.n[k] = static_cast<float>(fr.n[k]);
    st.var = fr.var;
    st.project = fr.project;
    set_plain(st, fr, model.p.frequency, model.A3[0]);
    st.hasQ = true;
    if (fr.var && !fr.plain) {  // framed: LE is 3 x 2 in the 3 x 3 layout, QE 2 x 2
        for (int k = 0; k < 3; ++k) st.LE[3 * k + 2] = 0.0f;
        st.QE[2] = st.QE[5] = st.QE[8] = 0.0f;
    }
    out.zero = false;
    out.normal_dependent = !fr.project;
    out.surviving = 1.0f;
}

// The surviving variance of lane l's kernel (out.QE too, which finish_level reads for projected
// kernels reused under a new normal), in double as filter_lanes_3d.
__attribute__((noinline)) inline float lane_surviving_3d(const Model& model, const GenSpec& spec,
                                                         const Frequency<3>& fr, const SetupLanes3& o, int l,
                                                         Prepared<3>& out) {
    static constexpr int sym[9] = {0, 1, 2, 1, 3, 4, 2, 4, 5};
    const double alpha = o.alpha[l];
    if (!fr.var) return static_cast<float>(alpha * std::exp(-o.e[l]));  // surviving_variance, aligned
    const double q = model.p.frequency * model.p.frequency * 4.0 * kPi * kPi * model.p.filter_sigma *
                     model.p.filter_sigma;
    if (fr.plain) {
        for (int k = 0; k < 9; ++k) out.QE[k] = q * o.S[sym[k]][l];
    } else {  // framed: E^T S E
        double SE[6];  // S E, rows k
        for (int k = 0; k < 3; ++k)
            for (int j = 0; j < 2; ++j)
                SE[2 * k + j] = o.S[sym[3 * k]][l] * fr.E[j] + o.S[sym[3 * k + 1]][l] * fr.E[3 + j] +
                                o.S[sym[3 * k + 2]][l] * fr.E[6 + j];
        for (int k = 0; k < 9; ++k) out.QE[k] = 0.0;
        for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 2; ++j)
                out.QE[3 * i + j] = q * (fr.E[i] * SE[j] + fr.E[3 + i] * SE[2 + j] + fr.E[6 + i] * SE[4 + j]);
    }
    return static_cast<float>(surviving_variance_oriented<3>(alpha, out.QE, fr, spec));
}

// shared_known: out holds unpack_shared_3d's part for this run and frame already.
NOISEPAINT_INLINE void unpack_lane_3d(const Model& model, const GenSpec& spec, const Frequency<3>& fr, bool want_var,
                                      const SetupLanes3& o, int l, bool shared_known, Prepared<3>& out) {
    Setup<3>& st = out.st;
    if (!shared_known) unpack_shared_3d(model, spec, fr, out);
    for (int k = 0; k < 3; ++k) st.ext[k] = o.ext[k][l];
    st.r2 = model.p.exhaustive ? std::numeric_limits<float>::infinity() : round_r2(o.r2[l]);
    for (int k = 0; k < 6; ++k) st.M[kUpper3[k]] = o.M[k][l];
    float e_half = 0.0f;
    if (fr.var && !fr.plain) {  // framed
        for (int k = 0; k < 3; ++k) {
            st.LE[3 * k] = o.LE[2 * k][l];
            st.LE[3 * k + 1] = o.LE[2 * k + 1][l];
        }
        st.QE[0] = o.QE[0][l];
        st.QE[1] = o.QE[1][l];
        st.QE[4] = o.QE[2][l];
    } else if (fr.var) {  // plain (run_points_lanes, run_surface_lanes): QE alone, no LE
        for (int k = 0; k < 6; ++k) st.QE[kUpper3[k]] = o.QE[k][l];
    } else {
        for (int k = 0; k < 3; ++k) st.m[k] = o.m[k][l];
        e_half = static_cast<float>(0.5 * o.e[l]);
    }
    st.e_half = e_half;
    out.alpha = o.alpha[l];
    out.amp = static_cast<float>(o.alpha[l]);
    // a set-up without the variance leaves out.surviving at unpack_shared_3d's 1
    if (want_var) out.surviving = lane_surviving_3d(model, spec, fr, o, l, out);
}

// One level of a sample in two steps. stage_level: the kernel's set-up, memoised from the
// previous sample when its inputs repeat; returns the memo slot holding it, plus 2 when the
// slot's set-up is shared but for the normal and the variance must come from the sample's
// normal. finish_level: the impulses and the sum (the value before the level's density
// normalisation). Between the two the next sample may be staged: a new set-up goes to the
// memo's other slot and leaves this one alone, and what samples sharing a set-up differ in
// (position, normal) is given to finish_level. Run in the order stage(i + 1), finish(i)
// (run_stages), the set-up's chain of dependent double operations (the footprint algebra,
// the inverse's division, the square roots) executes while the previous sample's inner loop
// does instead of holding up its own sample's. Either order gives the same values: the memo
// only skips work.
// rest_known: the caller knows that all inputs but F equal those of the previous sample it
// staged on this scratch in this call (a run of uv or solid samples, a surface run whose frame
// repeats); the key's rest is then neither compared nor written. Comparing it had cost each
// memo hit 15 ns in 2D and 30 ns in 3D. Both together, standalone, same run, 1024^2 grid:
// unfiltered uv 103 -> 87 ms, solid 201 -> 171 ms; filtered uv 125 -> 117 ms, solid
// 251 -> 232 ms.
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
    // aligned 2D kernels (uv with a Jacobian: its levels; plain uv runs take the lanes) call
    // their straight set-up here, inlined into the run, and prepare_kernel (out of line) only
    // when it declines: no call, no spills of the run's registers around it (measured when it
    // served plain uv: filtered aligned uv 115.7 -> 112.9 ms standalone). In 3D the same had
    // measured slower (solid 250 -> 260 ms): the call stays.
    if constexpr (D == 2) {
        if (!prepare_filtered_fast<D>(model, spec, cell, level, A, SG, F, fr, want_var, next.prepared))
            prepare_kernel<D>(model, spec, cell, level, A, SG, F, fr, want_var, next.prepared);
    } else {
        prepare_kernel<D>(model, spec, cell, level, A, SG, F, fr, want_var, next.prepared);
    }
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
    gather<D>(model, g, P.st, call, sc, frac);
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

// --- domains -------------------------------------------------------------------------------

// uv: J row-major 2x2 (d tangent_i / d uv_j) or null; F row-major 2x2 (d uv_i / d pixel_j) or null.
// sc_odd: with a Jacobian, the scratch for odd density levels (null: sc for both). A sample
// sums two levels; in a scratch each, both keep their gathered impulses, set-up memo and derived
// terms from one sample to the next (sharing one, they evicted each other's on every sample:
// 13-16x the cost of plain uv). The scratches only skip work: values are the same either way.

// uv without a Jacobian, the first step: -1 for a non-finite sample.
// rest_known: a later sample of a run (stage_level).
NOISEPAINT_INLINE int stage_uv(const Model& model, const double* uv, const double* F, uint64_t call, Scratch& sc,
                               bool want_var, bool rest_known = false) {
    if (!std::isfinite(uv[0]) || !std::isfinite(uv[1])) return -1;
    return stage_level<2>(model, model.spec_angle, model.g2.cell, 0, model.A2, model.SG2, F, model.fr_uv, call, sc,
                          want_var, rest_known);
}

// The second step of a single-level sample (uv without Jacobian, solid, surface): NaN when its
// stage found nothing to sum (staged < 0), else the level's sum times its normalisation.
template <int D>
NOISEPAINT_INLINE float finish_sample(const Model& model, double norm, int staged, const double* x, const double* n,
                                      uint64_t call, Scratch& sc, float* var_out) {
    if (staged < 0) {
        if (var_out) *var_out = NAN;
        return NAN;
    }
    const Grid& g = D == 2 ? model.g2 : model.g3;
    return static_cast<float>(norm) * finish_level<D>(model, g, staged, x, n, call, sc, var_out);
}

NOISEPAINT_INLINE float finish_uv(const Model& model, int staged, const double* uv, uint64_t call, Scratch& sc,
                                  float* var_out) {
    return finish_sample<2>(model, model.g2.norm, staged, uv, nullptr, call, sc, var_out);
}

inline void run_uv(const Model& model, const double* uv, const double* F, size_t begin, size_t end, uint64_t call,
                   Scratch& sc, float* values, float* var);

inline float eval_uv(const Model& model, const double* uv, const double* J, const double* F,
                     uint64_t call, Scratch& sc, float* var_out, Scratch* sc_odd = nullptr) {
    if (!J) {  // a run of one: filtered set-ups are computed in lanes (run_points_lanes)
        float value = 0.0f;
        run_uv(model, uv, F, 0, 1, call, sc, &value, var_out);
        return value;
    }
    if (!std::isfinite(uv[0]) || !std::isfinite(uv[1])) {
        if (var_out) *var_out = NAN;
        return NAN;
    }
    const Grid& g = model.g2;
    double Jm[4];
    bool finite = true;
    for (int k = 0; k < 4; ++k) {
        Jm[k] = J[k];
        finite = finite && std::isfinite(Jm[k]);
    }
    if (!finite) {
        if (var_out) *var_out = NAN;
        return NAN;
    }
    const double detJ = std::fabs(Jm[0] * Jm[3] - Jm[1] * Jm[2]);
    const double scale2 = Jm[0] * Jm[0] + Jm[1] * Jm[1] + Jm[2] * Jm[2] + Jm[3] * Jm[3];
    if (!(detJ < 1e300) || !(scale2 < 1e300)) {  // an area factor no impulse density can follow, or overflow
        if (var_out) *var_out = NAN;
        return NAN;
    }
    if (!(detJ > 1e-12 * scale2) || !(detJ > 1e-300)) {  // degenerate map: no surface to texture
        if (var_out) *var_out = 0.0f;
        return 0.0f;
    }
    // G = J^T J; A = (s G)^-1
    const double G[4] = {Jm[0] * Jm[0] + Jm[2] * Jm[2], Jm[0] * Jm[1] + Jm[2] * Jm[3],
                         Jm[0] * Jm[1] + Jm[2] * Jm[3], Jm[1] * Jm[1] + Jm[3] * Jm[3]};
    double Ginv[4];
    inverse_sym<2>(G, Ginv);
    double A[4], SG[4];
    for (int k = 0; k < 4; ++k) {
        A[k] = Ginv[k] / model.s;
        SG[k] = G[k] * model.s;
    }
    Frequency<2> fr;
    const double c = model.cos_o, s = model.sin_o;
    // e1 = J^T (c, s), e2 = J^T (-s, c)
    const double e1[2] = {Jm[0] * c + Jm[2] * s, Jm[1] * c + Jm[3] * s};
    const double e2[2] = {-Jm[0] * s + Jm[2] * c, -Jm[1] * s + Jm[3] * c};
    fr.E[0] = e1[0]; fr.E[1] = e2[0]; fr.E[2] = 0.0;
    fr.E[3] = e1[1]; fr.E[4] = e2[1]; fr.E[5] = 0.0;
    fr.var = model.p.isotropy > 0.0;
    const GenSpec& spec = model.spec_angle;
    // impulse density follows the area factor |det J|: blend the two levels of density 2^k
    // around it (cells 2^(-k/2) of the plain ones) with variance-preserving weights, continuous
    // in J. Steps of 2, not 4: the pair then costs 1.5-3 plain kernels' worth, not 2-5
    double t;
    const int k = split_log2(detJ, &t);  // log2 |det J| = k + t, t in [0, 1)
    // the finer level's cells are 2^(-(k+1)/2) of the plain ones: the sample is
    // |uv| F0 sqrt(2^(k+1)) of their periods from the origin
    if (!(std::max(std::fabs(uv[0]), std::fabs(uv[1])) * model.p.frequency * std::sqrt(pow2i(k + 1)) < kMaxPeriods)) {
        if (var_out) *var_out = NAN;
        return NAN;
    }
    double wa, wb;
    quarter_sincos(t, &wa, &wb);
    double out = 0.0;
    const double weights[2] = {wa, wb};
    for (int l = 0; l < 2; ++l) {
        if (weights[l] == 0.0) continue;
        const int level = k + l;  // cells 2^(-level/2) of the plain ones
        const int half = level >> 1;  // floor(level / 2)
        const double cell = g.cell * pow2i(-half) * (level & 1 ? 0.7071067811865476 : 1.0);
        const double norm = g.norm * std::sqrt(detJ * pow2i(-level));
        out += weights[l] * norm *
               eval_level<2>(model, g, spec, uv, cell, k + l, A, SG, F, fr, call,
                             ((k + l) & 1) && sc_odd ? *sc_odd : sc, l == 0 ? var_out : nullptr);
    }
    return static_cast<float>(out);
}

inline bool finite3(const double* v) {
    return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

// solid: F row-major 3x2 (d x_i / d pixel_j) or null.
NOISEPAINT_INLINE int stage_solid(const Model& model, const double* x, const double* F, uint64_t call, Scratch& sc,
                                  bool want_var, bool rest_known = false) {
    if (!finite3(x)) return -1;
    return stage_level<3>(model, model.spec_solid, model.g3.cell, 0, model.A3, model.SG3, F, model.fr_solid, call, sc,
                          want_var, rest_known);
}

NOISEPAINT_INLINE float finish_solid(const Model& model, int staged, const double* x, uint64_t call, Scratch& sc,
                                     float* var_out) {
    return finish_sample<3>(model, model.g3.norm, staged, x, nullptr, call, sc, var_out);
}

inline void run_solid(const Model& model, const double* x, const double* F, size_t begin, size_t end, uint64_t call,
                      Scratch& sc, float* values, float* var);

inline float eval_solid(const Model& model, const double* x, const double* F, uint64_t call,
                        Scratch& sc, float* var_out) {
    float value = 0.0f;  // a run of one: filtered set-ups are computed in lanes (run_points_lanes)
    run_solid(model, x, F, 0, 1, call, sc, &value, var_out);
    return value;
}

// surface: n a nonzero normal; d a direction (not parallel to n) or null (isotropic: the
// kernels are projected, and the sum needs the unit normal).
NOISEPAINT_INLINE void unit_normal(const double* n, double* nn) {
    const double nl = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int k = 0; k < 3; ++k) nn[k] = n[k] / nl;
}

// The tangent frame of a surface sample (n a nonzero normal, d a direction or null), memoised
// in the scratch while normal and direction repeat (a plane, a flat region); returns whether it
// repeated. fm.degenerate: d has no tangential part.
NOISEPAINT_INLINE bool surface_frame(const Model& model, const double* n, const double* d, uint64_t call, Scratch& sc) {
    auto& fm = sc.frame;
    const bool same_frame = fm.matches(n, d, call);
    if (!same_frame) {
        fm.set(n, d, call);
        fm.valid = true;
        fm.degenerate = false;
        double nn[3];
        unit_normal(n, nn);
        Frequency<3>& fr = fm.fr;
        fr = Frequency<3>();
        for (int k = 0; k < 3; ++k) fr.n[k] = nn[k];
        GenSpec& spec = fm.spec;
        if (d) {
            const double dn = d[0] * nn[0] + d[1] * nn[1] + d[2] * nn[2];
            double t[3] = {d[0] - dn * nn[0], d[1] - dn * nn[1], d[2] - dn * nn[2]};
            const double tl = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
            const double dl = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            if (!(tl > 1e-12 * dl)) {  // no tangential part: no direction (Python names the sample)
                fm.degenerate = true;
            } else {
                for (int k = 0; k < 3; ++k) t[k] /= tl;
                const double b[3] = {nn[1] * t[2] - nn[2] * t[1], nn[2] * t[0] - nn[0] * t[2],
                                     nn[0] * t[1] - nn[1] * t[0]};
                const double c = model.cos_o, s = model.sin_o;
                for (int k = 0; k < 3; ++k) {
                    fr.E[k * 3 + 0] = c * t[k] + s * b[k];
                    fr.E[k * 3 + 1] = -s * t[k] + c * b[k];
                    fr.E[k * 3 + 2] = 0.0;
                }
                fr.var = model.p.isotropy > 0.0;
                spec = model.spec_angle;
            }
        } else {
            for (int k = 0; k < 9; ++k) fr.E[k] = (k % 4 == 0) ? 1.0 : 0.0;
            fr.var = true;
            fr.project = true;
            fr.plain = true;
            spec = model.spec_surface_iso;
        }
        ++fm.stamp;
    }
    return same_frame;
}

// in_run: a later sample of a run; with the frame repeating, the set-up's rest is known to.
NOISEPAINT_INLINE int stage_surface(const Model& model, const double* x, const double* n, const double* d,
                                    const double* F, uint64_t call, Scratch& sc, bool want_var, bool in_run = false) {
    if (!finite3(x) || !finite3(n) || (d && !finite3(d))) return -1;
    const bool same_frame = surface_frame(model, n, d, call, sc);
    const auto& fm = sc.frame;
    if (fm.degenerate) return -1;
    return stage_level<3>(model, fm.spec, model.g3.cell, 0, model.A3, model.SG3, F, fm.fr, call, sc, want_var,
                          in_run && same_frame);
}

// d: as given to stage_surface (isotropic kernels are projected exactly when it is null).
NOISEPAINT_INLINE float finish_surface(const Model& model, int staged, const double* x, const double* n,
                                       const double* d, uint64_t call, Scratch& sc, float* var_out) {
    const Grid& g = model.g3;
    if (d || staged < 0) return finish_sample<3>(model, g.norm, staged, x, nullptr, call, sc, var_out);
    double nn[3];
    unit_normal(n, nn);  // as stage_surface computes it
    return finish_sample<3>(model, g.norm / std::sqrt(kProjectedVariance), staged, x, nn, call, sc, var_out);
}

inline void run_surface(const Model& model, const double* x, const double* n, const double* d, const double* F,
                        size_t begin, size_t end, uint64_t call, Scratch& sc, float* values, float* var);

inline float eval_surface(const Model& model, const double* x, const double* n, const double* d,
                          const double* F, uint64_t call, Scratch& sc, float* var_out) {
    float value = 0.0f;  // a run of one: filtered set-ups are computed in lanes (run_surface_lanes)
    run_surface(model, x, n, d, F, 0, 1, call, sc, &value, var_out);
    return value;
}

// Runs of samples [begin, end) of the single-level domains: the same values as eval_* one by
// one, each sample's set-up staged before the previous sample's sum (see stage_level).
// Arrays as for eval_*, indexed by sample (F, d: null or per sample); var: null or per sample.
// uv without Jacobian (D = 2) and solid (D = 3): points x, footprints F.
template <int D>
inline void run_points(const Model& model, const double* x, const double* F, size_t begin, size_t end, uint64_t call,
                       Scratch& sc, float* values, float* var) {
    constexpr int kF = 2 * D;  // footprint entries
    run_stages(
        begin, end,
        [&](size_t i) NOISEPAINT_INLINE_LAMBDA {
            const double* Fi = F ? F + kF * i : nullptr;
            if constexpr (D == 2)
                return stage_uv(model, x + 2 * i, Fi, call, sc, var != nullptr, i > begin);
            else
                return stage_solid(model, x + 3 * i, Fi, call, sc, var != nullptr, i > begin);
        },
        [&](size_t i, int staged) NOISEPAINT_INLINE_LAMBDA {
            values[i] = finish_sample<D>(model, D == 2 ? model.g2.norm : model.g3.norm, staged, x + D * i, nullptr,
                                         call, sc, var ? var + i : nullptr);
        });
}

// filter_lanes_3d's counterpart for uv without a Jacobian: the lobe a I (model.A2), P = a I + c F F^T,
// the expressions of prepare_aligned_2d (aligned kernels) and, for per-impulse orientations,
// LE = F0 a P^-1 E and QE = F0^2 E^T (a I - a^2 P^-1) E with the orientation frame E
// (model.fr_uv), in lanes. mu: the aligned kernels' frequency direction E v0.
template <bool Var>
__attribute__((noinline)) void filter_lanes_2d(const Model& model, const double* mu, SetupLanes2& o) {
    const double c = 4.0 * kPi * kPi * model.p.filter_sigma * model.p.filter_sigma;
    const double a = model.A2[0], detSG = model.SG2[0] * model.SG2[3], inv_cell = model.g2.inv_cell;
    const double F0 = model.p.frequency, m2 = 2.0 * kPi * kPi, ex = kExtent2;
    const double r2_scale = 1.001 * kExtent2 * inv_cell * inv_cell, u0 = a * mu[0], u1 = a * mu[1];
    // the orientation frame E (2 x 3, third column zero) of per-impulse orientations
    const double* Ef = model.fr_uv.E;
    const double E0 = Ef[0], E1 = Ef[1], E3 = Ef[3], E4 = Ef[4];
    const int positive = c > 0.0;
#pragma omp simd
    for (int l = 0; l < kSetupLanes; ++l) {
        const double f0 = o.F[0][l], f1 = o.F[1][l], f2 = o.F[2][l], f3 = o.F[3][l];
        const double i00 = f0 * f0 + f1 * f1, i01 = f0 * f2 + f1 * f3, i11 = f2 * f2 + f3 * f3;
        const double p00 = a + c * i00, p01 = c * i01, p11 = a + c * i11;
        const double detP = p00 * p11 - p01 * p01;
        const double inv = 1.0 / detP;
        const double q00 = p11 * inv, q01 = -p01 * inv, q11 = p00 * inv;
        const double alpha = 1.0 / std::sqrt(detSG * detP);
        const double e0 = std::sqrt(ex * p00), e1 = std::sqrt(ex * p11);
        const double cells = (2.0 * e0 * inv_cell + 1.0) * (2.0 * e1 * inv_cell + 1.0);
        o.ok[l] = positive & static_cast<int>(i00 != 0.0 || i11 != 0.0) & static_cast<int>(cells <= 1024.0) &
                  static_cast<int>(alpha >= 1e-10);
        o.ext[0][l] = e0;
        o.ext[1][l] = e1;
        o.alpha[l] = alpha;
        o.r2[l] = static_cast<float>(r2_scale * std::max(p00 + std::fabs(p01), std::fabs(p01) + p11));
        o.Pinv[0][l] = q00;
        o.Pinv[1][l] = q01;
        o.Pinv[2][l] = q11;
        o.M[0][l] = static_cast<float>(m2 * q00);
        o.M[1][l] = static_cast<float>(m2 * q01);
        o.M[2][l] = static_cast<float>(m2 * q11);
        if constexpr (Var) {  // LE = F0 a P^-1 E, QE = F0^2 E^T (a I - a^2 P^-1) E
            const double Q00 = a - a * a * q00, Q01 = 0.0 - a * a * q01, Q11 = a - a * a * q11;
            o.QE[0][l] = static_cast<float>(F0 * F0 * (E0 * E0 * Q00 + 2.0 * E0 * E3 * Q01 + E3 * E3 * Q11));
            o.QE[1][l] = static_cast<float>(F0 * F0 * (E0 * E1 * Q00 + (E0 * E4 + E3 * E1) * Q01 + E3 * E4 * Q11));
            o.QE[2][l] = static_cast<float>(F0 * F0 * (E1 * E1 * Q00 + 2.0 * E1 * E4 * Q01 + E4 * E4 * Q11));
            o.LE[0][l] = static_cast<float>(F0 * (a * (q00 * E0 + q01 * E3)));
            o.LE[1][l] = static_cast<float>(F0 * (a * (q00 * E1 + q01 * E4)));
            o.LE[2][l] = static_cast<float>(F0 * (a * (q01 * E0 + q11 * E3)));
            o.LE[3][l] = static_cast<float>(F0 * (a * (q01 * E1 + q11 * E4)));
        } else {
            const double m0 = q00 * u0 + q01 * u1, m1 = q01 * u0 + q11 * u1;
            o.m[0][l] = static_cast<float>(F0 * m0);
            o.m[1][l] = static_cast<float>(F0 * m1);
            o.e[l] = F0 * F0 * std::max(u0 * (mu[0] - m0) + u1 * (mu[1] - m1), 0.0);
        }
    }
}

// Lane l of filter_lanes_2d as a set-up, as prepare_aligned_2d writes one, in the three parts
// of unpack_lane_3d.
__attribute__((noinline)) inline void unpack_shared_2d(const Model& model, const GenSpec& spec,
                                                       const Frequency<2>& fr, Prepared<2>& out) {
    Setup<2>& st = out.st;
    st.spec = spec;
    st.cell = model.g2.cell;
    st.inv_cell = model.g2.inv_cell;
    st.level = 0;
    for (int k = 0; k < 3; ++k) st.n[k] = static_cast<float>(fr.n[k]);
    st.var = fr.var;
    st.project = false;
    st.hasQ = true;
    out.zero = false;
    out.normal_dependent = true;
    out.surviving = 1.0f;
}

__attribute__((noinline)) inline float lane_surviving_2d(const Model& model, const GenSpec& spec,
                                                         const Frequency<2>& fr, const SetupLanes2& o, int l) {
    const double alpha = o.alpha[l];
    if (!fr.var) return static_cast<float>(alpha * std::exp(-o.e[l]));  // surviving_variance, aligned
    // QE in double, as filter_lanes_2d
    const double F0 = model.p.frequency, a = model.A2[0];
    const double q00 = o.Pinv[0][l], q01 = o.Pinv[1][l], q11 = o.Pinv[2][l];
    const double Q00 = a - a * a * q00, Q01 = 0.0 - a * a * q01, Q11 = a - a * a * q11;
    const double E0 = fr.E[0], E1 = fr.E[1], E3 = fr.E[3], E4 = fr.E[4];
    const double qe00 = F0 * F0 * (E0 * E0 * Q00 + 2.0 * E0 * E3 * Q01 + E3 * E3 * Q11);
    const double qe01 = F0 * F0 * (E0 * E1 * Q00 + (E0 * E4 + E3 * E1) * Q01 + E3 * E4 * Q11);
    const double qe11 = F0 * F0 * (E1 * E1 * Q00 + 2.0 * E1 * E4 * Q01 + E4 * E4 * Q11);
    const double QE[9] = {qe00, qe01, 0.0, qe01, qe11, 0.0, 0.0, 0.0, 0.0};
    return static_cast<float>(surviving_variance_oriented<2>(alpha, QE, fr, spec));
}

NOISEPAINT_INLINE void unpack_lane_2d(const Model& model, const GenSpec& spec, const Frequency<2>& fr, bool want_var,
                                      const SetupLanes2& o, int l, bool shared_known, Prepared<2>& out) {
    Setup<2>& st = out.st;
    if (!shared_known) unpack_shared_2d(model, spec, fr, out);
    st.ext[0] = o.ext[0][l];
    st.ext[1] = o.ext[1][l];
    st.r2 = model.p.exhaustive ? std::numeric_limits<float>::infinity() : round_r2(o.r2[l]);
    st.M[0] = o.M[0][l];
    st.M[1] = st.M[2] = o.M[1][l];
    st.M[3] = o.M[2][l];
    float e_half = 0.0f;
    if (fr.var) {  // only what the 2D inner loop reads (accumulate_oriented_2d)
        st.QE[0] = o.QE[0][l];
        st.QE[1] = o.QE[1][l];
        st.QE[4] = o.QE[2][l];
        st.LE[0] = o.LE[0][l];
        st.LE[1] = o.LE[1][l];
        st.LE[3] = o.LE[2][l];
        st.LE[4] = o.LE[3][l];
    } else {
        st.m[0] = o.m[0][l];
        st.m[1] = o.m[1][l];
        e_half = static_cast<float>(0.5 * o.e[l]);
    }
    st.e_half = e_half;
    out.alpha = o.alpha[l];
    out.amp = static_cast<float>(o.alpha[l]);
    if (want_var) out.surviving = lane_surviving_2d(model, spec, fr, o, l);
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

// The lane set-ups of kernels with per-impulse orientations (var) or aligned ones.
inline void filter_lanes(const Model& model, bool var, const double* mu, SetupLanes2& L) {  // uv
    if (var)
        filter_lanes_2d<true>(model, mu, L);
    else
        filter_lanes_2d<false>(model, mu, L);
}
inline void filter_lanes(const Model& model, int kind, SetupLanes3& L) {
    if (kind == kPlainLanes)
        filter_lanes_3d<kPlainLanes>(model, L);
    else if (kind == kFramedLanes)
        filter_lanes_3d<kFramedLanes>(model, L);
    else
        filter_lanes_3d<kAlignedLanes>(model, L);
}

// Footprints of N entries equal bit for bit (a set-up's reuse).
template <int N>
NOISEPAINT_INLINE bool same_footprint(const double* a, const double* b) {
    bool eq = true;
    for (int k = 0; k < N; ++k) eq = eq && same_bits(a[k], b[k]);
    return eq;
}

// Filtered uv (without Jacobian) or solid samples [begin, end): their set-ups kSetupLanes at a
// time in vector lanes (filter_lanes_2d, filter_lanes_3d), computed when a sample first needs
// them, then each sample's sum. A sample whose footprint repeats the last set-up's bit for bit
// reuses it (texels of one triangle in a bake); one the lanes decline takes the generic path
// (stage_uv, stage_solid). Same values as one by one: every lane is computed alike.
template <int D>
inline void run_points_lanes(const Model& model, const double* x, const double* F, size_t begin, size_t end,
                             uint64_t call, Scratch& sc, float* values, float* var) {
    constexpr int kF = 2 * D;
    const Frequency<D>& fr = [&]() -> const Frequency<D>& {
        if constexpr (D == 2) return model.fr_uv; else return model.fr_solid;
    }();
    const GenSpec& spec = D == 2 ? model.spec_angle : model.spec_solid;
    const bool want_var = var != nullptr;
    double mu[3] = {0, 0, 0}, Amu[3];
    aligned_frequency<D>(fr, D == 2 ? model.A2 : model.A3, mu, Amu);
    const auto same_f = same_footprint<kF>;
    const uint64_t run = ++sc.lane_runs;
    int last = -1;                  // the slot of the last set-up (a memo slot)
    const double* last_f = nullptr;  // its footprint
    for (size_t b = begin; b < end; b += kSetupLanes) {
        const int n = static_cast<int>(std::min<size_t>(kSetupLanes, end - b));
        bool computed = false;  // the lanes, computed when a sample first needs them
        const auto compute = [&]() NOISEPAINT_INLINE_LAMBDA {
            auto& L = [&]() -> auto& {
                if constexpr (D == 2) return sc.lanes2; else return sc.lanes3;
            }();
            for (int j = 0; j < kSetupLanes; ++j) {
                const double* src = F + kF * (b + std::min(j, n - 1));
                for (int k = 0; k < kF; ++k) L.F[k][j] = src[k];
                if constexpr (D == 3)
                    for (int k = 0; k < 3; ++k) L.mu[k][j] = mu[k];
            }
            if constexpr (D == 2)
                filter_lanes(model, fr.var, mu, L);
            else
                filter_lanes(model, fr.var ? kPlainLanes : kAlignedLanes, L);
            computed = true;
        };
        for (int j = 0; j < n; ++j) {
            const size_t i = b + j;
            const double* xi = x + D * i;
            const double* Fi = F + kF * i;
            int staged = -1;
            const bool finite = D == 2 ? std::isfinite(xi[0]) && std::isfinite(xi[1]) : finite3(xi);
            if (finite) {
                if (last >= 0 && same_f(Fi, last_f)) {
                    staged = last;
                } else {
                    if (!computed) compute();
                    const int ok = D == 2 ? sc.lanes2.ok[j] : sc.lanes3.ok[j];
                    if (ok)
                        staged = take_lane<D>(model, spec, fr, want_var, sc, j, run, 0);
                    else if constexpr (D == 2)
                        staged = stage_uv(model, xi, Fi, call, sc, want_var);
                    else
                        staged = stage_solid(model, xi, Fi, call, sc, want_var);
                }
                if (staged >= 0) {
                    last = staged & 1;
                    last_f = Fi;
                }
            }
            values[i] = finish_sample<D>(model, D == 2 ? model.g2.norm : model.g3.norm, staged, xi, nullptr, call, sc,
                                         var ? var + i : nullptr);
        }
    }
}

inline void run_uv(const Model& model, const double* uv, const double* F, size_t begin, size_t end, uint64_t call,
                   Scratch& sc, float* values, float* var) {
    if (F && !model.p.generic_setups)  // the lanes take every uv kernel without Jacobian (an isotropic lobe)
        run_points_lanes<2>(model, uv, F, begin, end, call, sc, values, var);
    else
        run_points<2>(model, uv, F, begin, end, call, sc, values, var);
}

inline void run_solid(const Model& model, const double* x, const double* F, size_t begin, size_t end, uint64_t call,
                      Scratch& sc, float* values, float* var) {
    if (F && !model.p.generic_setups)
        run_points_lanes<3>(model, x, F, begin, end, call, sc, values, var);
    else
        run_points<3>(model, x, F, begin, end, call, sc, values, var);
}

// Filtered surface samples [begin, end) (kernels aligned along a direction field, with angles
// spread around it, or isotropic, projected), as run_points_lanes: each sample's frame first (memoised while
// normal and direction repeat), then the set-ups of kSetupLanes samples in vector lanes, then
// each sample's sum. A sample reuses the last set-up when its footprint repeats bit for bit and,
// for aligned kernels, its frame too (isotropic kernels use the normal only where the sum and
// the variance read it).
inline void run_surface_lanes(const Model& model, const double* x, const double* n, const double* d, const double* F,
                              size_t begin, size_t end, uint64_t call, Scratch& sc, float* values, float* var) {
    const bool want_var = var != nullptr;
    SetupLanes3& L = sc.lanes3;
    const auto same_f = same_footprint<6>;
    const uint64_t run = ++sc.lane_runs;
    const bool projected = d == nullptr;
    // isotropic: projected, E = I; with a direction field: aligned, or angles in the frame
    const int kind = projected ? kPlainLanes : model.p.isotropy > 0.0 ? kFramedLanes : kAlignedLanes;
    int last = -1;                  // the slot of the last set-up (a memo slot)
    const double* last_f = nullptr;  // its footprint
    uint64_t last_stamp = 0;         // its frame
    for (size_t b = begin; b < end; b += kSetupLanes) {
        const int cnt = static_cast<int>(std::min<size_t>(kSetupLanes, end - b));
        for (int j = 0; j < cnt; ++j) {
            const size_t i = b + j;
            auto& lf = sc.lane_frames[j];
            const double* di = d ? d + 3 * i : nullptr;
            lf.valid = false;
            lf.at = j;
            if (!finite3(x + 3 * i) || !finite3(n + 3 * i) || (di && !finite3(di))) continue;
            surface_frame(model, n + 3 * i, di, call, sc);
            const auto& fm = sc.frame;
            if (fm.degenerate) continue;
            lf.stamp = fm.stamp;
            // the frame is copied only where it changed (a plane, a flat region: never)
            for (int k = j - 1; k >= 0; --k)
                if (sc.lane_frames[k].valid) {
                    if (sc.lane_frames[k].stamp == fm.stamp) lf.at = sc.lane_frames[k].at;
                    break;
                }
            if (lf.at == j) {
                lf.fr = fm.fr;
                lf.spec = fm.spec;
            }
            lf.valid = true;
            if (kind == kAlignedLanes) {  // the frequency direction E v0
                double Amu[3], mu[3];
                aligned_frequency<3>(fm.fr, model.A3, mu, Amu);
                for (int k = 0; k < 3; ++k) L.mu[k][j] = mu[k];
            } else if (kind == kFramedLanes) {  // the frame's two columns
                for (int k = 0; k < 3; ++k) {
                    L.E[2 * k][j] = fm.fr.E[3 * k];
                    L.E[2 * k + 1][j] = fm.fr.E[3 * k + 1];
                }
            }
        }
        bool computed = false;  // the lanes, computed when a sample first needs them
        const auto compute = [&]() NOISEPAINT_INLINE_LAMBDA {
            int src = 0;  // lanes without an eligible sample repeat another lane's inputs
            for (int j = 0; j < cnt; ++j)
                if (sc.lane_frames[j].valid) src = j;
            for (int j = 0; j < kSetupLanes; ++j) {
                const int from = j < cnt && sc.lane_frames[j].valid ? j : src;
                for (int k = 0; k < 6; ++k) L.F[k][j] = F[6 * (b + from) + k];
                if (from != j) {  // the frame's inputs (an eligible lane has its own already)
                    for (int k = 0; k < 3; ++k) L.mu[k][j] = L.mu[k][from];
                    for (int k = 0; k < 6; ++k) L.E[k][j] = L.E[k][from];
                }
            }
            filter_lanes(model, kind, L);
            computed = true;
        };
        for (int j = 0; j < cnt; ++j) {
            const size_t i = b + j;
            const double* di = d ? d + 3 * i : nullptr;
            const double* Fi = F + 6 * i;
            const auto& lf = sc.lane_frames[j];
            const auto& frame = sc.lane_frames[lf.at];
            int staged = -1;
            bool lanes = true;  // a set-up from the lanes (whose reuse under a new normal is exact)
            if (lf.valid && last >= 0 && same_f(Fi, last_f) && (projected || lf.stamp == last_stamp)) {
                staged = last | (projected && want_var ? 2 : 0);  // the variance from this normal
            } else if (lf.valid) {
                if (!computed) compute();
                if (L.ok[j]) {
                    staged = take_lane<3>(model, frame.spec, frame.fr, want_var, sc, j, run, lf.stamp);
                } else {
                    lanes = false;
                    staged = stage_surface(model, x + 3 * i, n + 3 * i, di, Fi, call, sc, want_var);
                }
            } else {
                lanes = false;  // no value (non-finite, degenerate)
            }
            if (staged >= 0 && lanes) {
                last = staged & 1;
                last_f = Fi;
                last_stamp = lf.stamp;
            } else if (staged >= 0) {
                last = -1;  // a generic set-up (stage_surface reuses those itself)
            }
            values[i] = finish_surface(model, staged, x + 3 * i, n + 3 * i, di, call, sc, var ? var + i : nullptr);
        }
    }
}

inline void run_surface(const Model& model, const double* x, const double* n, const double* d, const double* F,
                        size_t begin, size_t end, uint64_t call, Scratch& sc, float* values, float* var) {
    if (F && !model.p.generic_setups) {  // the lanes take every surface kernel (see run_surface_lanes)
        run_surface_lanes(model, x, n, d, F, begin, end, call, sc, values, var);
        return;
    }
    run_stages(
        begin, end,
        [&](size_t i) NOISEPAINT_INLINE_LAMBDA {
            return stage_surface(model, x + 3 * i, n + 3 * i, d ? d + 3 * i : nullptr, F ? F + 6 * i : nullptr, call,
                                 sc, var != nullptr, i > begin);
        },
        [&](size_t i, int staged) NOISEPAINT_INLINE_LAMBDA {
            values[i] = finish_surface(model, staged, x + 3 * i, n + 3 * i, d ? d + 3 * i : nullptr, call, sc,
                                       var ? var + i : nullptr);
        });
}

}  // namespace noisepaint::gabor

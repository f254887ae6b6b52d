// noisepaint/hash.h — counter-based random numbers for impulse processes.
//
//   mix64(z)                 64-bit finaliser (splitmix64 constants); a bijection on uint64
//   seed_key(s)              the per-seed constant that cell_key takes
//   cell_key(i, j, k, l, sk) identity tag of an integer cell (i, j, k), a level l and a seed key
//   hash32(x)                32-bit integer finaliser (Wellons' low-bias constants): impulse
//                            draws, 16 lanes to an AVX-512 vector
//   fold32(k)                a 64-bit key folded and hashed to 32 bits
//   unit_bits(x, b)          uniform in [0, 1) from the low b bits of x
//
// Cells are keyed by hashing their integer coordinates, never by a Morton index: Morton seeds
// repeat every 65 536 cells and correlate neighbours (see docs/gabor-math).
// ------------------------------------------------------------------------------------------
#pragma once
#include <cstdint>

namespace noisepaint {

inline uint64_t mix64(uint64_t z) {
    z ^= z >> 30;
    z *= 0xbf58476d1ce4e5b9ULL;
    z ^= z >> 27;
    z *= 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return z;
}

// One multiply-add per coordinate, not yet mixed: an identity tag for a cell, injective along
// each axis (odd multipliers are bijections). Two cells share a tag only where
// di A + dj B + dk C + dl D = 0 mod 2^64, which for these constants needs coordinates millions of
// cells apart. (XOR-ing the products instead tagged (-i, j) and (i, -j) alike whenever i and j
// have the same lowest set bit: -iA ^ iA depends on nothing else.) Draw from it only through a
// finaliser (fold32, mix64): neighbouring tags are correlated.
inline uint64_t seed_key(uint64_t seed) { return mix64(seed + 0x9e3779b97f4a7c15ULL); }

constexpr uint64_t kCellMult[4] = {0x9e3779b97f4a7c15ULL, 0xd1b54a32d192ed03ULL, 0xaef17502108ef2d9ULL,
                                   0xbf58476d1ce4e5b9ULL};

inline uint64_t cell_key(int64_t i, int64_t j, int64_t k, int32_t level, uint64_t seed_k) {
    const uint64_t h = static_cast<uint64_t>(i) * kCellMult[0] + static_cast<uint64_t>(j) * kCellMult[1] +
                       static_cast<uint64_t>(k) * kCellMult[2] +
                       static_cast<uint64_t>(static_cast<uint32_t>(level)) * kCellMult[3];
    return h ^ seed_k;
}

inline uint32_t hash32(uint32_t x) {
    x ^= x >> 16;
    x *= 0x7feb352dU;
    x ^= x >> 15;
    x *= 0x846ca68bU;
    x ^= x >> 16;
    return x;
}

inline uint32_t fold32(uint64_t k) { return hash32(static_cast<uint32_t>(k ^ (k >> 32))); }

// Uniform in [0, 1) from the low `bits` bits of x.
inline float unit_bits(uint64_t x, int bits) {
    return static_cast<float>(x & ((uint64_t(1) << bits) - 1)) *
           (1.0f / static_cast<float>(uint64_t(1) << bits));
}

inline float unit_bits(uint32_t x, int bits) {
    return static_cast<float>(x & ((uint32_t(1) << bits) - 1)) * (1.0f / static_cast<float>(uint32_t(1) << bits));
}

inline double unit_double(uint64_t x) {  // 53 bits, [0, 1)
    return static_cast<double>(x >> 11) * (1.0 / 9007199254740992.0);
}

}  // namespace noisepaint

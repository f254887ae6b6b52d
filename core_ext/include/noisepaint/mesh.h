// noisepaint/mesh.h — what loading a mesh needs besides reading it.
//
//   weld_exact(positions, n, faces, m) -> (kept, remap)   merge vertices whose positions are equal
//       (as numbers: 0 and -0 alike), keeping first occurrences in order; faces are remapped
//   unique_edges(faces, m, nv) -> (edges, counts)         every undirected edge once, smaller index
//       first, sorted by (a, b), with the number of faces using it
//   components(edges, nv, used, label) -> count           connected pieces among the used vertices;
//       with `label`, each used vertex's piece (0, 1, ... in order of their smallest vertex), -1
//       for an unused one
// ------------------------------------------------------------------------------------------
#pragma once
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <unordered_map>
#include <vector>

namespace noisepaint {

// Vertex i becomes remap[i]; kept[j] is the first vertex of position j (kept.size() positions).
inline void weld_exact(const double* positions, size_t n, std::vector<int64_t>& kept, std::vector<int64_t>& remap) {
    struct Key {
        uint64_t b[3];
        bool operator==(const Key& o) const { return b[0] == o.b[0] && b[1] == o.b[1] && b[2] == o.b[2]; }
    };
    struct Hash {
        size_t operator()(const Key& k) const {
            uint64_t h = k.b[0] * 0x9e3779b97f4a7c15ULL ^ k.b[1] * 0xd1b54a32d192ed03ULL ^ k.b[2] * 0xaef17502108ef2d9ULL;
            return static_cast<size_t>(h ^ (h >> 29));
        }
    };
    std::unordered_map<Key, int64_t, Hash> seen;
    seen.reserve(n);
    kept.clear();
    remap.resize(n);
    for (size_t i = 0; i < n; ++i) {
        Key k;
        for (int c = 0; c < 3; ++c) {
            const double v = positions[3 * i + c] + 0.0;  // -0 and 0 are one position
            std::memcpy(&k.b[c], &v, sizeof v);
        }
        auto [it, fresh] = seen.emplace(k, static_cast<int64_t>(kept.size()));
        if (fresh) kept.push_back(static_cast<int64_t>(i));
        remap[i] = it->second;
    }
}

inline void unique_edges(const int64_t* faces, size_t m, int64_t nv, std::vector<int64_t>& edges,
                         std::vector<int64_t>& counts) {
    std::vector<int64_t> keys(3 * m);
    for (size_t f = 0; f < m; ++f)
        for (int e = 0; e < 3; ++e) {
            const int64_t a = faces[3 * f + e], b = faces[3 * f + (e + 1) % 3];
            keys[3 * f + e] = std::min(a, b) * nv + std::max(a, b);
        }
    std::sort(keys.begin(), keys.end());
    edges.clear();
    counts.clear();
    for (size_t i = 0; i < keys.size();) {
        size_t j = i;
        while (j < keys.size() && keys[j] == keys[i]) ++j;
        edges.push_back(keys[i] / nv);
        edges.push_back(keys[i] % nv);
        counts.push_back(static_cast<int64_t>(j - i));
        i = j;
    }
}

inline int64_t components(const int64_t* edges, size_t k, int64_t nv, const uint8_t* used,
                          int64_t* label = nullptr) {
    std::vector<int64_t> parent(static_cast<size_t>(nv));
    std::iota(parent.begin(), parent.end(), int64_t(0));
    const auto root = [&](int64_t v) {
        while (parent[v] != v) v = parent[v] = parent[parent[v]];
        return v;
    };
    for (size_t e = 0; e < k; ++e) {
        const int64_t a = root(edges[2 * e]), b = root(edges[2 * e + 1]);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
    int64_t count = 0;
    for (int64_t v = 0; v < nv; ++v) {
        // a root is its piece's smallest vertex (unions keep the smaller), met before the rest
        if (used[v] && root(v) == v) {
            if (label) label[v] = count;
            ++count;
        }
        if (label) label[v] = used[v] ? label[root(v)] : -1;
    }
    return count;
}

}  // namespace noisepaint

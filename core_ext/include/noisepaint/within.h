// noisepaint/within.h — which points lie within a distance of a set of voxel centres: what a
// repainted impulse field reaches (paint/nearby.py; a dab changes a few thousand voxels, and the
// canvas asks this of some 10^4 texels).
//
//   lattice_within(centres, m, g, points, n, hops, out, max_lattice) -> bool
//       out[i] = whether points[i] lies within hops[i] of some centre (the answer of a
//       nearest-neighbour query per point, which the tests compare with). The centres lie on a
//       lattice of spacing g up to rounding (others are right too, only slower). Returns false,
//       out untouched, when the lattice would exceed max_lattice points.
//
// 1. Each centre marks its lattice point on a grid padded by the largest hop.
// 2. An exact Euclidean distance transform of the marks (Felzenszwalb and Huttenlocher's lower
//    envelope of parabolas, one axis at a time) gives every lattice point's distance to the
//    nearest mark, and which mark that is.
// 3. A point's distance to the centres is at most its distance to the centre of its lattice
//    point's nearest mark (upper), and at least the transform's distance at that lattice point
//    less the point's offset from it and the largest offset of a centre from its mark (lower).
// 4. Only points with lower <= hop < upper (a shell about a voxel thick) are checked exactly,
//    against the centres binned in cells of the largest hop: the 27 cells around a point hold
//    every centre within its hop.
// ------------------------------------------------------------------------------------------
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace noisepaint::within {

namespace detail {

// The 1D squared distance transform of f (n values) with the site each value comes from:
// d[q] = min_p (q - p)^2 + f[p], site[q] the argmin: the lower envelope of the parabolas rooted
// at each p, v its sites from the left and z the abscissas where each takes over. v, z: scratch
// of n and n + 1.
inline void transform_line(const double* f, int64_t n, double* d, int64_t* site, int64_t* v, double* z) {
    const auto crossing = [f](int64_t q, int64_t p) {
        return ((f[q] + double(q) * double(q)) - (f[p] + double(p) * double(p))) / (2.0 * double(q - p));
    };
    int64_t k = 0;
    v[0] = 0;
    z[0] = -INFINITY;
    z[1] = INFINITY;
    for (int64_t q = 1; q < n; ++q) {
        double s = crossing(q, v[k]);
        while (s <= z[k]) {  // z[0] = -inf ends it
            --k;
            s = crossing(q, v[k]);
        }
        ++k;
        v[k] = q;
        z[k] = s;
        z[k + 1] = INFINITY;
    }
    k = 0;
    for (int64_t q = 0; q < n; ++q) {
        while (z[k + 1] < double(q)) ++k;
        const double dq = double(q - v[k]);
        d[q] = dq * dq + f[v[k]];
        site[q] = v[k];
    }
}

}  // namespace detail

inline bool lattice_within(const double* centres, int64_t m, double g, const double* points, int64_t n,
                           const double* hops, bool* out, int64_t max_lattice) {
    for (int64_t i = 0; i < n; ++i) out[i] = false;
    if (m == 0 || n == 0) return true;
    double top = 0.0;
    for (int64_t i = 0; i < n; ++i) top = std::max(top, hops[i]);  // NaN hops answer false below
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int64_t j = 0; j < m; ++j)
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], centres[3 * j + a]);
            hi[a] = std::max(hi[a], centres[3 * j + a]);
        }
    const int64_t pad = static_cast<int64_t>(std::ceil(top / g)) + 1;
    int64_t shape[3];
    std::vector<int64_t> mark(3 * m);
    for (int64_t j = 0; j < m; ++j)
        for (int a = 0; a < 3; ++a) mark[3 * j + a] = std::llround((centres[3 * j + a] - lo[a]) / g) + pad;
    double volume = 1.0;
    for (int a = 0; a < 3; ++a) {
        shape[a] = std::llround((hi[a] - lo[a]) / g) + 2 * pad + 1;
        volume *= double(shape[a]);
    }
    if (volume > double(max_lattice)) return false;
    const int64_t stride[3] = {shape[1] * shape[2], shape[2], 1}, total = shape[0] * shape[1] * shape[2];
    // the marks, each with one of its centres; how far a centre lies from its mark
    std::vector<int64_t> which(static_cast<size_t>(total), -1);
    double slack = 0.0;
    for (int64_t j = 0; j < m; ++j) {
        int64_t key = 0;
        double off2 = 0.0;
        for (int a = 0; a < 3; ++a) {
            key += mark[3 * j + a] * stride[a];
            const double o = centres[3 * j + a] - (lo[a] + g * double(mark[3 * j + a] - pad));
            off2 += o * o;
        }
        which[static_cast<size_t>(key)] = j;
        slack = std::max(slack, std::sqrt(off2));
    }
    // 2. the transform, axis 2 (contiguous) first; nearest: the flat index of the nearest mark.
    // Unmarked points start beyond any squared distance on the lattice, small enough that sums
    // of squares stay exact in double.
    const double far = 4.0 * double(shape[0] * shape[0] + shape[1] * shape[1] + shape[2] * shape[2]) + 1.0;
    std::vector<double> dist(static_cast<size_t>(total)), f, d;
    std::vector<int64_t> nearest(static_cast<size_t>(total)), near_in, site, v;
    std::vector<double> z;
    for (int64_t k = 0; k < total; ++k) {
        const bool marked = which[static_cast<size_t>(k)] >= 0;
        dist[static_cast<size_t>(k)] = marked ? 0.0 : far;
        nearest[static_cast<size_t>(k)] = marked ? k : -1;
    }
    for (int axis = 2; axis >= 0; --axis) {
        const int64_t len = shape[axis], step = stride[axis];
        f.resize(len);
        d.resize(len);
        near_in.resize(len);
        site.resize(len);
        v.resize(len);
        z.resize(len + 1);
        for (int64_t base = 0; base < total; ++base) {
            if ((base / step) % len != 0) continue;  // a line starts where its axis index is 0
            for (int64_t q = 0; q < len; ++q) {
                f[q] = dist[static_cast<size_t>(base + q * step)];
                near_in[q] = nearest[static_cast<size_t>(base + q * step)];
            }
            detail::transform_line(f.data(), len, d.data(), site.data(), v.data(), z.data());
            for (int64_t q = 0; q < len; ++q) {
                dist[static_cast<size_t>(base + q * step)] = d[q];
                nearest[static_cast<size_t>(base + q * step)] = near_in[site[q]];
            }
        }
    }
    // 4.'s bins: cells of the largest hop over the centres' box
    const double cell = top > 0.0 ? top : g;
    int64_t bins[3];
    for (int a = 0; a < 3; ++a) bins[a] = static_cast<int64_t>(std::floor((hi[a] - lo[a]) / cell)) + 1;
    const auto bin_of = [&](const double* p, int a) {
        return static_cast<int64_t>(std::floor((p[a] - lo[a]) / cell));
    };
    std::vector<int64_t> start(static_cast<size_t>(bins[0] * bins[1] * bins[2] + 1), 0), members(m);
    for (int64_t j = 0; j < m; ++j) {
        const int64_t b = (bin_of(centres + 3 * j, 0) * bins[1] + bin_of(centres + 3 * j, 1)) * bins[2] +
                          bin_of(centres + 3 * j, 2);
        ++start[static_cast<size_t>(b + 1)];
    }
    for (size_t b = 1; b < start.size(); ++b) start[b] += start[b - 1];
    {
        std::vector<int64_t> fill(start.begin(), start.end() - 1);
        for (int64_t j = 0; j < m; ++j) {
            const int64_t b = (bin_of(centres + 3 * j, 0) * bins[1] + bin_of(centres + 3 * j, 1)) * bins[2] +
                              bin_of(centres + 3 * j, 2);
            members[static_cast<size_t>(fill[static_cast<size_t>(b)]++)] = j;
        }
    }
    const auto exact = [&](const double* p, double h) {
        int64_t b[3];
        for (int a = 0; a < 3; ++a) b[a] = bin_of(p, a);
        for (int64_t i = std::max<int64_t>(b[0] - 1, 0); i <= std::min(b[0] + 1, bins[0] - 1); ++i)
            for (int64_t j = std::max<int64_t>(b[1] - 1, 0); j <= std::min(b[1] + 1, bins[1] - 1); ++j)
                for (int64_t k = std::max<int64_t>(b[2] - 1, 0); k <= std::min(b[2] + 1, bins[2] - 1); ++k) {
                    const int64_t at = (i * bins[1] + j) * bins[2] + k;
                    for (int64_t s = start[static_cast<size_t>(at)]; s < start[static_cast<size_t>(at + 1)]; ++s) {
                        const double* c = centres + 3 * members[static_cast<size_t>(s)];
                        const double e0 = p[0] - c[0], e1 = p[1] - c[1], e2 = p[2] - c[2];
                        if (std::sqrt(e0 * e0 + e1 * e1 + e2 * e2) <= h) return true;
                    }
                }
        return false;
    };
    // 3. each point's bounds
    for (int64_t i = 0; i < n; ++i) {
        const double* p = points + 3 * i;
        const double h = hops[i];
        if (!(h >= 0.0)) continue;
        int64_t key = 0;
        double off2 = 0.0;
        bool inside = true;
        for (int a = 0; a < 3; ++a) {
            const double u = (p[a] - lo[a]) / g;
            if (!(std::fabs(u) < 1e15)) {  // NaN or far beyond: lies farther than any hop
                inside = false;
                break;
            }
            const int64_t at = std::llround(u) + pad;
            // points rounding outside the lattice lie more than (pad - 1/2) g >= top from every centre
            if (at < 0 || at >= shape[a]) {
                inside = false;
                break;
            }
            key += at * stride[a];
            const double o = p[a] - (lo[a] + g * double(at - pad));
            off2 += o * o;
        }
        if (!inside) continue;
        const int64_t mk = nearest[static_cast<size_t>(key)];
        if (mk >= 0) {
            const double* c = centres + 3 * which[static_cast<size_t>(mk)];
            const double e0 = p[0] - c[0], e1 = p[1] - c[1], e2 = p[2] - c[2];
            if (std::sqrt(e0 * e0 + e1 * e1 + e2 * e2) <= h) {
                out[i] = true;
                continue;
            }
        }
        // the bound loses a few ulps to rounding: a point that near its hop is checked exactly
        const double lower = std::sqrt(dist[static_cast<size_t>(key)]) * g - std::sqrt(off2) - slack;
        if (mk < 0 || lower <= h * (1.0 + 1e-9) + 1e-12 * g) out[i] = exact(p, h);
    }
    return true;
}

}  // namespace noisepaint::within

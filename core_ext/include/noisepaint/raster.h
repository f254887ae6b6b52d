// noisepaint/raster.h — rasterisation of a uv atlas into texels, dilated for bilinear lookups.
//
// A bilinear lookup at a point of a chart reads the four texels whose centres surround it: up to
// one texel (in x and in y) beyond the chart's border. So every texel whose centre lies within
// one texel of a triangle (the square [c - 1, c + 1]^2 around its centre touches it) gets that
// triangle, with the barycentrics of its centre — outside the triangle for such a border texel,
// i.e. the triangle's plane extended to the texel centre. A lookup anywhere in a chart then reads
// only texels of that chart, and interpolates the noise across the border instead of clamping it
// (so the two sides of a seam agree to interpolation accuracy).
//
// Triangles are in texel coordinates (x right, y down; texel (i, j) is the square
// [i, i+1] x [j, j+1]). Where several triangles claim a texel: a triangle containing the
// centre wins over one only within reach, then the nearest, then the lowest index —
// so the result does not depend on thread count or on the order rows are processed.
// ------------------------------------------------------------------------------------------
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace noisepaint::raster {

struct Tile {
    int64_t x0, y0;  // top-left texel of the tile
    int64_t w, h;
};

// Output arrays for one tile, row-major (h, w): face (-1 = empty), bary (h, w, 3),
// cover (0 empty, 1 centre within a texel of the triangle, 2 centre inside).
struct Target {
    int32_t* face;
    double* bary;
    uint8_t* cover;
};

struct Prepared {
    double p[3][2];
    double e[3][2];   // edge vectors p[k+1] - p[k], oriented so that inside is e x (c - p) >= 0
    double slack[3];  // |ex| + |ey|: the edge function's reach over a texel either way
    double inv_area2;
    double lo[2], hi[2];
    bool ok;
    bool flipped;  // p[1] and p[2] swapped to make the winding positive
};

inline Prepared prepare(const double* tri) {
    Prepared t{};
    for (int k = 0; k < 3; ++k) {
        t.p[k][0] = tri[2 * k];
        t.p[k][1] = tri[2 * k + 1];
    }
    const double area2 = (t.p[1][0] - t.p[0][0]) * (t.p[2][1] - t.p[0][1]) -
                         (t.p[1][1] - t.p[0][1]) * (t.p[2][0] - t.p[0][0]);
    t.ok = std::isfinite(area2) && std::fabs(area2) > 1e-12;
    if (!t.ok) return t;
    t.flipped = area2 < 0;
    if (t.flipped) std::swap(t.p[1], t.p[2]);  // positive winding from here on: inside is e x (c - p) >= 0
    t.inv_area2 = 1.0 / std::fabs(area2);
    for (int k = 0; k < 3; ++k) {
        const int n = (k + 1) % 3;
        t.e[k][0] = t.p[n][0] - t.p[k][0];
        t.e[k][1] = t.p[n][1] - t.p[k][1];
        t.slack[k] = std::fabs(t.e[k][0]) + std::fabs(t.e[k][1]);
    }
    for (int d = 0; d < 2; ++d) {
        t.lo[d] = std::min({t.p[0][d], t.p[1][d], t.p[2][d]});
        t.hi[d] = std::max({t.p[0][d], t.p[1][d], t.p[2][d]});
    }
    return t;
}

// Closest point of segment [a, a + e] to c, and its squared distance.
inline double segment_closest(const double* a, const double* e, double cx, double cy, double* q) {
    const double ee = e[0] * e[0] + e[1] * e[1];
    double s = ((cx - a[0]) * e[0] + (cy - a[1]) * e[1]) / ee;
    s = std::min(1.0, std::max(0.0, s));
    q[0] = a[0] + s * e[0];
    q[1] = a[1] + s * e[1];
    const double dx = cx - q[0], dy = cy - q[1];
    return dx * dx + dy * dy;
}

// Rasterise the triangles `order` (ascending indices) into rows [row0, row1) of the tile.
// `best` holds the current claim's rank per texel: -1 for a centre inside, else squared distance.
// Returns the number of texels whose centre lies strictly inside a triangle when another one
// already contains it: overlapping uvs (mirrored or stacked charts), which a surface bake cannot
// serve on both sides.
inline int64_t raster_rows(const std::vector<int32_t>& order, const std::vector<Prepared>& prep,
                        const Tile& tile, int64_t row0, int64_t row1, Target out, std::vector<double>& best) {
    const int64_t W = tile.w;
    int64_t overlaps = 0;
    std::fill(best.begin(), best.begin() + (row1 - row0) * W, std::numeric_limits<double>::infinity());
    for (const int32_t f : order) {
        const Prepared& t = prep[static_cast<size_t>(f)];
        // texels whose centre x + 1/2 is within one texel of the bounding box [lo, hi]
        const int64_t xa = std::max<int64_t>(tile.x0, static_cast<int64_t>(std::ceil(t.lo[0] - 1.5)));
        const int64_t xb = std::min<int64_t>(tile.x0 + W - 1, static_cast<int64_t>(std::floor(t.hi[0] + 0.5)));
        const int64_t ya = std::max<int64_t>(tile.y0 + row0, static_cast<int64_t>(std::ceil(t.lo[1] - 1.5)));
        const int64_t yb = std::min<int64_t>(tile.y0 + row1 - 1, static_cast<int64_t>(std::floor(t.hi[1] + 0.5)));
        for (int64_t y = ya; y <= yb; ++y) {
            const double cy = static_cast<double>(y) + 0.5;
            const int64_t r = y - tile.y0;
            for (int64_t x = xa; x <= xb; ++x) {
                const double cx = static_cast<double>(x) + 0.5;
                double ef[3];
                bool touches = true, inside = true;
                for (int k = 0; k < 3; ++k) {
                    ef[k] = t.e[k][0] * (cy - t.p[k][1]) - t.e[k][1] * (cx - t.p[k][0]);
                    inside = inside && ef[k] >= 0.0;
                    touches = touches && ef[k] + t.slack[k] >= 0.0;
                }
                if (!touches) continue;
                double rank = -1.0;  // inside; else the squared distance to the triangle
                if (!inside) {
                    rank = std::numeric_limits<double>::infinity();
                    for (int k = 0; k < 3; ++k) {
                        double qk[2];
                        rank = std::min(rank, segment_closest(t.p[k], t.e[k], cx, cy, qk));
                    }
                    if (!(rank <= 2.0)) continue;  // within reach only by rounding
                }
                const size_t at = static_cast<size_t>((r - row0) * W + (x - tile.x0));
                if (!(rank < best[at])) {
                    // strictly inside (beyond rounding): a centre on a shared edge is no overlap
                    if (inside && best[at] < 0.0 && ef[0] > 1e-9 * t.slack[0] && ef[1] > 1e-9 * t.slack[1] &&
                        ef[2] > 1e-9 * t.slack[2])
                        ++overlaps;
                    continue;
                }
                best[at] = rank;
                // barycentrics of the centre (the edge functions over twice the area), in the
                // original vertex order; they sum to 1 up to rounding
                double l[3] = {ef[1] * t.inv_area2, ef[2] * t.inv_area2, ef[0] * t.inv_area2};
                const double s = l[0] + l[1] + l[2];
                for (int k = 0; k < 3; ++k) l[k] /= s;
                if (t.flipped) std::swap(l[1], l[2]);
                const size_t pix = static_cast<size_t>(r * W + (x - tile.x0));
                out.face[pix] = f;
                out.cover[pix] = inside ? 2 : 1;
                for (int k = 0; k < 3; ++k) out.bary[3 * pix + k] = l[k];
            }
        }
    }
    return overlaps;
}

}  // namespace noisepaint::raster

namespace noisepaint::raster {

// Pull-push fill: every texel with filled[i] == 0 gets a value from the first coarser level of
// a pyramid of filled-only 2x2 averages that has data there (bilinear, so the fill is smooth);
// filled texels are unchanged.
inline void pull_push(float* img, const uint8_t* filled, int64_t w, int64_t h) {
    struct Level {
        int64_t w, h;
        std::vector<float> v;
        std::vector<uint8_t> has;
    };
    std::vector<Level> levels;
    {
        Level l0{w, h, {}, {}};
        levels.push_back(std::move(l0));
    }
    auto value_at = [&](size_t k, int64_t x, int64_t y) -> float {
        return k == 0 ? img[y * w + x] : levels[k].v[static_cast<size_t>(y * levels[k].w + x)];
    };
    auto has_at = [&](size_t k, int64_t x, int64_t y) -> bool {
        return k == 0 ? filled[y * w + x] != 0 : levels[k].has[static_cast<size_t>(y * levels[k].w + x)] != 0;
    };
    while (levels.back().w > 1 || levels.back().h > 1) {
        const size_t k = levels.size() - 1;
        const int64_t pw = levels[k].w, ph = levels[k].h;
        Level c{(pw + 1) / 2, (ph + 1) / 2, {}, {}};
        c.v.assign(static_cast<size_t>(c.w * c.h), 0.0f);
        c.has.assign(static_cast<size_t>(c.w * c.h), 0);
        for (int64_t y = 0; y < c.h; ++y)
            for (int64_t x = 0; x < c.w; ++x) {
                double sum = 0.0;
                int count = 0;
                for (int64_t dy = 0; dy < 2; ++dy)
                    for (int64_t dx = 0; dx < 2; ++dx) {
                        const int64_t fx = 2 * x + dx, fy = 2 * y + dy;
                        if (fx < pw && fy < ph && has_at(k, fx, fy)) {
                            sum += value_at(k, fx, fy);
                            ++count;
                        }
                    }
                if (count) {
                    c.v[static_cast<size_t>(y * c.w + x)] = static_cast<float>(sum / count);
                    c.has[static_cast<size_t>(y * c.w + x)] = 1;
                }
            }
        levels.push_back(std::move(c));
    }
    for (size_t k = levels.size() - 1; k-- > 0;) {
        const int64_t lw = k == 0 ? w : levels[k].w, lh = k == 0 ? h : levels[k].h;
        const Level& c = levels[k + 1];
        for (int64_t y = 0; y < lh; ++y)
            for (int64_t x = 0; x < lw; ++x) {
                if (has_at(k, x, y)) continue;
                // bilinear in the coarser level (texel centres at 2X + 1/2 of this level)
                const double fx = std::max(0.0, (x + 0.5) * 0.5 - 0.5), fy = std::max(0.0, (y + 0.5) * 0.5 - 0.5);
                const int64_t x0 = std::min<int64_t>(static_cast<int64_t>(fx), c.w - 1);
                const int64_t y0 = std::min<int64_t>(static_cast<int64_t>(fy), c.h - 1);
                const int64_t x1 = std::min<int64_t>(x0 + 1, c.w - 1), y1 = std::min<int64_t>(y0 + 1, c.h - 1);
                const double tx = fx - x0, ty = fy - y0;
                auto at = [&](int64_t X, int64_t Y) { return double(c.v[static_cast<size_t>(Y * c.w + X)]); };
                const float up = static_cast<float>((1 - ty) * ((1 - tx) * at(x0, y0) + tx * at(x1, y0)) +
                                                    ty * ((1 - tx) * at(x0, y1) + tx * at(x1, y1)));
                if (k == 0) {
                    img[y * w + x] = up;
                } else {
                    levels[k].v[static_cast<size_t>(y * lw + x)] = up;
                }
            }
    }
}

}  // namespace noisepaint::raster

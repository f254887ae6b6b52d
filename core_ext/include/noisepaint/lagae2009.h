// noisepaint/lagae2009.h — the straightforward algorithm of Lagae et al. 2009: the benchmark baseline.
//
//   make_baseline(dim, ...)        the model's constants
//   baseline_2d(b, x, y)           2D sparse Gabor convolution, point by point
//   baseline_3d(b, x, y, z)        its 3D counterpart (27 cells)
//
// The baseline for benchmarks and for quality comparisons, kept deliberately plain: cells of
// the kernel radius, a Poisson number of impulses per cell (mean N / pi, N impulses per kernel)
// drawn with a per-cell linear congruential generator, weights uniform in [-1, 1], libm exp and
// cos, 3^d cells per sample, no phase. Cells are seeded by a hash of their index (not the
// paper's Morton code, which repeats every 65 536 cells). Output is divided by the analytic
// standard deviation of that process (truncation ignored): roughly unit variance.
// ------------------------------------------------------------------------------------------
#pragma once
#include <cmath>
#include <cstdint>

#include "hash.h"

namespace noisepaint::lagae2009 {

constexpr double kPi = 3.141592653589793;

class Lcg {
  public:
    explicit Lcg(uint64_t seed) : state_(seed) {}
    double uniform() {  // [0, 1)
        state_ = state_ * 6364136223846793005ULL + 1442695040888963407ULL;
        return static_cast<double>(state_ >> 32) * (1.0 / 4294967296.0);
    }
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
    unsigned poisson(double mean) {
        const double limit = std::exp(-mean);
        double prod = uniform();
        unsigned n = 0;
        while (prod > limit) {
            prod *= uniform();
            ++n;
        }
        return n;
    }

  private:
    uint64_t state_;
};

struct Baseline {
    double F0, a, omega, radius, lambda, norm;
    bool isotropic;
    uint64_t seed;
};

inline Baseline make_baseline(int dim, double frequency, double bandwidth, double omega,
                                bool isotropic, double impulses, uint64_t seed) {
    Baseline r;
    const double b2 = std::pow(2.0, bandwidth);
    r.F0 = frequency;
    r.a = frequency * (b2 - 1.0) / (b2 + 1.0) * std::sqrt(kPi / std::log(2.0));
    r.omega = omega;
    r.isotropic = isotropic;
    r.radius = std::sqrt(-std::log(0.05) / kPi) / r.a;
    const double support = dim == 2 ? kPi * r.radius * r.radius
                                    : 4.0 / 3.0 * kPi * r.radius * r.radius * r.radius;
    r.lambda = impulses / support;
    double var;
    if (dim == 2)
        var = r.lambda / 3.0 / (4.0 * r.a * r.a) *
              (isotropic ? 1.0 : 1.0 + std::exp(-2.0 * kPi * r.F0 * r.F0 / (r.a * r.a)));
    else
        var = r.lambda / 3.0 / (4.0 * std::sqrt(2.0) * r.a * r.a * r.a) *
              (isotropic ? 1.0 : 1.0 + std::exp(-2.0 * kPi * r.F0 * r.F0 / (r.a * r.a)));
    r.norm = 1.0 / std::sqrt(var);
    r.seed = seed;
    return r;
}

inline double baseline_2d(const Baseline& r, double x, double y) {
    const double gx = x / r.radius, gy = y / r.radius;
    const double ix = std::floor(gx), iy = std::floor(gy);
    const double fx = gx - ix, fy = gy - iy;
    double sum = 0.0;
    for (int di = -1; di <= 1; ++di)
        for (int dj = -1; dj <= 1; ++dj) {
            Lcg rng(mix64(cell_key(int64_t(ix) + di, int64_t(iy) + dj, 0, 0, seed_key(r.seed))));
            const unsigned n = rng.poisson(r.lambda * r.radius * r.radius);
            for (unsigned k = 0; k < n; ++k) {
                const double xi = rng.uniform(), yi = rng.uniform();
                const double wi = rng.uniform(-1.0, 1.0);
                const double om = r.isotropic ? rng.uniform(0.0, 2.0 * kPi) : r.omega;
                const double xk = (fx - di - xi), yk = (fy - dj - yi);
                if (xk * xk + yk * yk < 1.0) {
                    const double px = xk * r.radius, py = yk * r.radius;
                    sum += wi * std::exp(-kPi * r.a * r.a * (px * px + py * py)) *
                           std::cos(2.0 * kPi * r.F0 * (px * std::cos(om) + py * std::sin(om)));
                }
            }
        }
    return sum * r.norm;
}

inline double baseline_3d(const Baseline& r, double x, double y, double z) {
    const double g[3] = {x / r.radius, y / r.radius, z / r.radius};
    const double i[3] = {std::floor(g[0]), std::floor(g[1]), std::floor(g[2])};
    const double f[3] = {g[0] - i[0], g[1] - i[1], g[2] - i[2]};
    const double cr = r.radius;
    double sum = 0.0;
    for (int di = -1; di <= 1; ++di)
        for (int dj = -1; dj <= 1; ++dj)
            for (int dk = -1; dk <= 1; ++dk) {
                Lcg rng(mix64(cell_key(int64_t(i[0]) + di, int64_t(i[1]) + dj, int64_t(i[2]) + dk, 0, seed_key(r.seed))));
                const unsigned n = rng.poisson(r.lambda * cr * cr * cr);
                for (unsigned k = 0; k < n; ++k) {
                    const double xi = rng.uniform(), yi = rng.uniform(), zi = rng.uniform();
                    const double wi = rng.uniform(-1.0, 1.0);
                    double ox = std::cos(r.omega), oy = std::sin(r.omega), oz = 0.0;
                    if (r.isotropic) {  // uniform on the sphere
                        oz = rng.uniform(-1.0, 1.0);
                        const double ph = rng.uniform(0.0, 2.0 * kPi);
                        const double st = std::sqrt(1.0 - oz * oz);
                        ox = st * std::cos(ph);
                        oy = st * std::sin(ph);
                    }
                    const double xk = f[0] - di - xi, yk = f[1] - dj - yi, zk = f[2] - dk - zi;
                    if (xk * xk + yk * yk + zk * zk < 1.0) {
                        const double px = xk * cr, py = yk * cr, pz = zk * cr;
                        sum += wi * std::exp(-kPi * r.a * r.a * (px * px + py * py + pz * pz)) *
                               std::cos(2.0 * kPi * r.F0 * (px * ox + py * oy + pz * oz));
                    }
                }
            }
    return sum * r.norm;
}

}  // namespace noisepaint::lagae2009

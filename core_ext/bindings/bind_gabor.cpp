// Thin nanobind layer over noisepaint/gabor.h and gabor_reference.h: arrays in, arrays out,
// the GIL released while the kernels run, Ctrl-C honoured between chunks. Shapes and values
// are validated in Python (noisepaint.noise.gabor); the strict array types here are the backstop.
// The coordinates' range (see Coords) is checked here, by the workers.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <vector>
#include <optional>
#include <thread>

#include "noisepaint/gabor.h"
#include "noisepaint/gabor_reference.h"
#include "noisepaint/parallel.h"

namespace nb = nanobind;
using namespace nb::literals;
using noisepaint::gabor::Model;
using noisepaint::gabor::Params;
using noisepaint::gabor::Scratch;

namespace {

template <int... S>
using In = nb::ndarray<const double, nb::shape<S...>, nb::c_contig, nb::device::cpu>;
using Out = nb::ndarray<nb::numpy, float, nb::ndim<1>>;

std::atomic<uint64_t> g_call{1};

// Scratch buffers outlive calls, so that a call does not pay for fresh pages (and the other
// cores for the unmapping). Nothing in a scratch changes a value: every reuse is keyed by the
// call's number.
class ScratchPool {
  public:
    std::vector<std::unique_ptr<Scratch>> take(size_t count) {
        std::vector<std::unique_ptr<Scratch>> out;
        std::lock_guard<std::mutex> lock(mutex_);
        while (out.size() < count && !free_.empty()) {
            out.push_back(std::move(free_.back()));
            free_.pop_back();
        }
        out.resize(count);  // the rest are made by the workers that use them
        return out;
    }
    void give(std::vector<std::unique_ptr<Scratch>>& used) {
        std::lock_guard<std::mutex> lock(mutex_);
        for (auto& sc : used)
            if (sc && free_.size() < kKeep) free_.push_back(std::move(sc));
    }

  private:
    static constexpr size_t kKeep = 16;
    std::mutex mutex_;
    std::vector<std::unique_ptr<Scratch>> free_;
};

ScratchPool& scratch_pool() {
    static ScratchPool* pool = new ScratchPool();  // never destroyed: safe at interpreter exit
    return *pool;
}

Out make_out(size_t n, float** data) {
    *data = new float[n > 0 ? n : 1];
    nb::capsule owner(*data, [](void* p) noexcept { delete[] static_cast<float*>(p); });
    return Out(*data, {n}, owner);
}

int resolve_threads(std::optional<int> threads) {
    if (threads && *threads > 0) return *threads;
    const unsigned hc = std::thread::hardware_concurrency();
    return hc > 0 ? static_cast<int>(hc) : 1;
}

// The sample coordinates a call checks before it evaluates them: |x| * frequency above 1e12
// periods is beyond what double precision places within an impulse cell. Checked by the
// workers, chunk by chunk (in a serial pass before the call it had cost 1.2-1.8 ms a million
// samples, 2 % of a 2-thread grid call, while the other worker waited).
struct Coords {
    const char* name;    // the argument, for the message
    const double* x;     // (n, dim), row-major
    int dim;
    double frequency;
};
using noisepaint::gabor::kMaxPeriods;

// The largest finite |x| of samples [begin, end). Non-finite coordinates are skipped: a
// non-finite sample gives NaN, not an error (a > m is false for a NaN a, a <= max for an
// infinite one), and hides no other sample's huge coordinate.
double largest_coordinate(const Coords& c, size_t begin, size_t end) {
    constexpr double kFinite = std::numeric_limits<double>::max();
    double m = 0.0;
    const double* x = c.x + begin * static_cast<size_t>(c.dim);
    const size_t count = (end - begin) * static_cast<size_t>(c.dim);
    for (size_t i = 0; i < count; ++i) {
        const double a = std::fabs(x[i]);
        m = a > m && a <= kFinite ? a : m;
    }
    return m;
}

// Runs chunk(begin, end, call, scratch, values, var|null, second scratch) over [0, n) in
// chunks; returns (values, variance|None). The second scratch (null unless `pair`) is for uv
// with Jacobians. With `coords`, every chunk first finds its largest coordinate; once any
// exceeds kMaxPeriods the remaining chunks are only scanned, not evaluated, and the call raises
// ValueError naming the argument and the largest coordinate of all.
template <class Chunk>
nb::tuple run(size_t n, std::optional<int> threads, bool want_var, Chunk&& chunk, bool pair = false,
              const Coords* coords = nullptr) {
    float* values = nullptr;
    float* var = nullptr;
    Out out_values = make_out(n, &values);
    Out out_var;
    if (want_var) out_var = make_out(n, &var);
    const uint64_t call = g_call.fetch_add(1);
    const int workers = resolve_threads(threads);
    bool finished;
    std::vector<double> largest(static_cast<size_t>(std::max(workers, 1)), 0.0);  // per worker
    std::atomic<bool> too_far{false};
    const double limit = coords ? kMaxPeriods / coords->frequency : 0.0;
    {
        nb::gil_scoped_release release;
        // one scratch (gathered impulses, cell cache) per worker, or two
        const size_t per = pair ? 2 : 1;
        auto scratch = scratch_pool().take(static_cast<size_t>(workers) * per);
        finished = noisepaint::parallel_for(
            n, workers, 1024,
            [&](size_t begin, size_t end, int worker) {
                if (coords) {
                    const double m = largest_coordinate(*coords, begin, end);
                    double& w = largest[static_cast<size_t>(worker)];
                    w = std::max(w, m);
                    if (m > limit) too_far.store(true, std::memory_order_relaxed);
                    if (too_far.load(std::memory_order_relaxed)) return;
                }
                auto& sc = scratch[static_cast<size_t>(worker) * per];
                if (!sc) sc = std::make_unique<Scratch>();
                Scratch* second = nullptr;
                if (pair) {
                    auto& s2 = scratch[static_cast<size_t>(worker) * per + 1];
                    if (!s2) s2 = std::make_unique<Scratch>();
                    second = s2.get();
                }
                chunk(begin, end, call, *sc, values, var, second);
            },
            [] {
                nb::gil_scoped_acquire acquire;
                return PyErr_CheckSignals() != 0;
            });
        scratch_pool().give(scratch);
    }
    if (!finished) throw nb::python_error();
    if (too_far.load()) {
        const double biggest = *std::max_element(largest.begin(), largest.end());
        char msg[400];
        std::snprintf(msg, sizeof msg,
                      "%s reach %.3g: at frequency %g that is %.3g periods from the origin, beyond what double "
                      "precision resolves (1e12); shift the coordinates towards the origin or lower the frequency",
                      coords->name, biggest, coords->frequency, biggest * coords->frequency);
        throw nb::value_error(msg);
    }
    if (want_var) return nb::make_tuple(out_values, out_var);
    return nb::make_tuple(out_values, nb::none());
}

// The work of one sample of scaling_probe: 8 x 16 independent multiply-adds, 32 rounds, on
// values that stay in registers (no memory traffic, nothing shared between threads): what one
// core can do, to set a 2-thread ratio beside.
float probe_sample(size_t i) {
    float a[8][16];
    for (int k = 0; k < 8; ++k)
        for (int l = 0; l < 16; ++l) a[k][l] = static_cast<float>(i & 1023) * 1e-6f + 1e-3f * (k * 16 + l);
    for (int round = 0; round < 32; ++round)
#pragma GCC unroll 8
        for (int k = 0; k < 8; ++k)
#pragma omp simd
            for (int l = 0; l < 16; ++l) a[k][l] = a[k][l] * 0.999f + 1e-3f;
#pragma GCC unroll 8
    for (int k = 1; k < 8; ++k)
#pragma omp simd
        for (int l = 0; l < 16; ++l) a[0][l] += a[k][l];
    float sum = 0.0f;
    for (int l = 0; l < 16; ++l) sum += a[0][l];
    return sum;
}

}  // namespace

void bind_gabor(nb::module_& m) {
    nb::class_<Params>(m, "GaborParams", "Raw parameters of the C++ Gabor model (validated in Python).")
        .def(nb::init<>())
        .def_rw("frequency", &Params::frequency)
        .def_rw("bandwidth", &Params::bandwidth)
        .def_rw("orientation", &Params::orientation)
        .def_rw("isotropy", &Params::isotropy)
        .def_rw("impulses", &Params::impulses)
        .def_rw("impulses_3d", &Params::impulses_3d)
        .def_rw("process", &Params::process)
        .def_rw("seed", &Params::seed)
        .def_rw("filter_sigma", &Params::filter_sigma)
        .def_rw("exhaustive", &Params::exhaustive, "tests only: 3D sums over every gathered impulse")
        .def_rw("generic_setups", &Params::generic_setups,
                "tests only: filtered set-ups by the generic path, in double (no vector lanes, no straight framed 2D set-up)")
        .def("set_axis", [](Params& p, double x, double y, double z) {
            p.axis[0] = x; p.axis[1] = y; p.axis[2] = z;
        });

    nb::class_<Model>(m, "GaborModel", "Derived constants and evaluation of one Gabor noise.")
        .def(nb::init<const Params&>(), "params"_a)
        .def_prop_ro("kernel_width", [](const Model& md) { return md.a; })
        .def_prop_ro("radius", [](const Model& md) { return md.R; })
        .def_prop_ro("cell_2d", [](const Model& md) { return md.g2.cell; })
        .def_prop_ro("cell_3d", [](const Model& md) { return md.g3.cell; })
        .def_prop_ro("density_2d", [](const Model& md) { return md.g2.density; })
        .def_prop_ro("density_3d", [](const Model& md) { return md.g3.density; })
        .def_prop_ro("per_cell_2d", [](const Model& md) { return md.g2.per_cell; })
        .def_prop_ro("per_cell_3d", [](const Model& md) { return md.g3.per_cell; })
        .def("uv",
             [](const Model& md, In<-1, 2> uv, std::optional<In<-1, 2, 2>> jac,
                std::optional<In<-1, 2, 2>> fp, std::optional<int> threads, bool want_var) {
                 const double* u = uv.data();
                 const Coords coords{"uv", u, 2, md.p.frequency};
                 const double* J = jac ? jac->data() : nullptr;
                 const double* F = fp ? fp->data() : nullptr;
                 return run(
                     uv.shape(0), threads, want_var,
                     [&](size_t begin, size_t end, uint64_t call, Scratch& sc, float* values, float* var,
                         Scratch* odd) {
                         if (!J) return noisepaint::gabor::run_uv(md, u, F, begin, end, call, sc, values, var);
                         for (size_t i = begin; i < end; ++i)
                             values[i] = noisepaint::gabor::eval_uv(md, u + 2 * i, J + 4 * i, F ? F + 4 * i : nullptr,
                                                                    call, sc, var ? var + i : nullptr, odd);
                     },
                     J != nullptr, &coords);
             },
             "uv"_a, "jacobians"_a.none(), "footprints"_a.none(), "threads"_a.none(), "want_variance"_a)
        .def("solid",
             [](const Model& md, In<-1, 3> pts, std::optional<In<-1, 3, 2>> fp, std::optional<int> threads,
                bool want_var) {
                 const double* x = pts.data();
                 const Coords coords{"points", x, 3, md.p.frequency};
                 const double* F = fp ? fp->data() : nullptr;
                 return run(
                     pts.shape(0), threads, want_var,
                     [&](size_t begin, size_t end, uint64_t call, Scratch& sc, float* values, float* var, Scratch*) {
                         noisepaint::gabor::run_solid(md, x, F, begin, end, call, sc, values, var);
                     },
                     false, &coords);
             },
             "points"_a, "footprints"_a.none(), "threads"_a.none(), "want_variance"_a)
        .def("surface",
             [](const Model& md, In<-1, 3> pts, In<-1, 3> nrm, std::optional<In<-1, 3>> dirs,
                std::optional<In<-1, 3, 2>> fp, std::optional<int> threads, bool want_var) {
                 const double* x = pts.data();
                 const double* n = nrm.data();
                 const double* d = dirs ? dirs->data() : nullptr;
                 const double* F = fp ? fp->data() : nullptr;
                 const Coords coords{"points", x, 3, md.p.frequency};
                 return run(
                     pts.shape(0), threads, want_var,
                     [&](size_t begin, size_t end, uint64_t call, Scratch& sc, float* values, float* var, Scratch*) {
                         noisepaint::gabor::run_surface(md, x, n, d, F, begin, end, call, sc, values, var);
                     },
                     false, &coords);
             },
             "points"_a, "normals"_a, "directions"_a.none(), "footprints"_a.none(), "threads"_a.none(),
             "want_variance"_a);

    m.def(
        "degenerate_frames",
        [](In<-1, 3> nrm, std::optional<In<-1, 3>> dirs) {
            // counts and first indices of zero normals and of directions with no tangential part
            const size_t n = nrm.shape(0);
            const double* N = nrm.data();
            const double* Dd = dirs ? dirs->data() : nullptr;
            int64_t zero_n = 0, first_n = -1, bad_d = 0, first_d = -1;
            {
                nb::gil_scoped_release release;
                for (size_t i = 0; i < n; ++i) {
                    const double* a = N + 3 * i;
                    const double nn = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
                    if (nn == 0.0) {
                        if (zero_n++ == 0) first_n = static_cast<int64_t>(i);
                        continue;
                    }
                    if (!Dd || !std::isfinite(nn)) continue;
                    const double* d = Dd + 3 * i;
                    const double dn = (d[0] * a[0] + d[1] * a[1] + d[2] * a[2]) / nn;
                    const double t0 = d[0] - dn * a[0], t1 = d[1] - dn * a[1], t2 = d[2] - dn * a[2];
                    const double tt = t0 * t0 + t1 * t1 + t2 * t2, dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                    if (!(tt > 1e-24 * dd) && std::isfinite(dd)) {
                        if (bad_d++ == 0) first_d = static_cast<int64_t>(i);
                    }
                }
            }
            return nb::make_tuple(zero_n, first_n, bad_d, first_d);
        },
        "normals"_a, "directions"_a.none(),
        "(zero normals, first index, directions without a tangential part, first index)");

    m.def(
        "reference_gabor",
        [](nb::ndarray<const double, nb::shape<-1, -1>, nb::c_contig, nb::device::cpu> pts, double frequency,
           double bandwidth, double orientation, bool isotropic, double impulses, uint64_t seed,
           std::optional<int> threads) {
            const size_t dim = pts.shape(1);
            if (dim != 2 && dim != 3) throw nb::value_error("points must be (n, 2) or (n, 3)");
            const auto ref = noisepaint::reference::make_reference(int(dim), frequency, bandwidth, orientation,
                                                                   isotropic, impulses, seed);
            const double* x = pts.data();
            nb::tuple res = run(pts.shape(0), threads, false,
                                [&](size_t begin, size_t end, uint64_t, Scratch&, float* values, float*, Scratch*) {
                                    for (size_t i = begin; i < end; ++i) {
                                        const double* p = x + dim * i;
                                        values[i] = static_cast<float>(
                                            dim == 2 ? noisepaint::reference::reference_gabor_2d(ref, p[0], p[1])
                                                     : noisepaint::reference::reference_gabor_3d(ref, p[0], p[1], p[2]));
                                    }
                                });
            return nb::object(res[0]);
        },
        "points"_a, "frequency"_a, "bandwidth"_a, "orientation"_a, "isotropic"_a, "impulses"_a = 64.0,
        "seed"_a = 0, "threads"_a.none() = nb::none(),
        "The plain Lagae et al. 2009 algorithm (Poisson process, 3^d cells, libm): the benchmark baseline.");

    m.def(
        "scaling_probe",
        [](size_t samples, std::optional<int> threads) {
            nb::tuple res = run(samples, threads, false,
                                [&](size_t begin, size_t end, uint64_t, Scratch&, float* values, float*, Scratch*) {
                                    for (size_t i = begin; i < end; ++i) values[i] = probe_sample(i);
                                });
            return nb::object(res[0]);
        },
        "samples"_a, "threads"_a.none() = nb::none(),
        "Pure arithmetic per 'sample' (register-resident multiply-adds, no memory traffic) through the same "
        "threads, chunks and output as the noise calls: the benchmark's measure of how far this machine "
        "scales from 1 to 2 threads at that moment.");
}

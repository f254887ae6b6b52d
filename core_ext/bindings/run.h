// Shared by the extension modules: one parallel call over samples. Outputs allocated here, the
// GIL released while the kernels run, Ctrl-C honoured between chunks, one Scratch per worker from
// a pool that outlives calls, and (with Coords) the samples' range checked by the workers.
#pragma once
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "noisepaint/gabor.h"
#include "noisepaint/parallel.h"

namespace noisepaint::bindings {

namespace nb = nanobind;
using gabor::Scratch;

template <int... S>
using In = nb::ndarray<const double, nb::shape<S...>, nb::c_contig, nb::device::cpu>;
using Out = nb::ndarray<nb::numpy, float, nb::ndim<1>>;

inline std::atomic<uint64_t> g_call{1};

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

inline ScratchPool& scratch_pool() {
    static ScratchPool* pool = new ScratchPool();  // never destroyed: safe at interpreter exit
    return *pool;
}

inline Out make_out(size_t n, float** data) {
    *data = new float[n > 0 ? n : 1];
    nb::capsule owner(*data, [](void* p) noexcept { delete[] static_cast<float*>(p); });
    return Out(*data, {n}, owner);
}

inline int resolve_threads(std::optional<int> threads) {
    if (threads && *threads > 0) return *threads;
    const unsigned hc = std::thread::hardware_concurrency();
    return hc > 0 ? static_cast<int>(hc) : 1;
}

// The sample coordinates a call checks before it evaluates them: |x| * frequency above 1e12
// periods is beyond what double precision places within an impulse cell. Checked by the
// workers, chunk by chunk: a serial pass before the call would leave the other workers idle.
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
inline double largest_coordinate(const Coords& c, size_t begin, size_t end) {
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

}  // namespace noisepaint::bindings

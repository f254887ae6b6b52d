// noisepaint/parallel.h — deterministic, cancellable parallel loop over samples.
//
//   parallel_for(n, threads, grain, body, poll) -> bool
//     body(begin, end, worker) runs on disjoint ranges [begin, end); worker in [0, threads).
//     poll() is called on the calling thread between chunks, at most every ~30 ms; returning
//     true cancels the remaining chunks. Returns false when cancelled.
// Results must not depend on which worker runs a chunk: bodies write only their own range.
// ------------------------------------------------------------------------------------------
#pragma once
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace noisepaint {

template <class Body, class Poll>
bool parallel_for(size_t n, int threads, size_t grain, Body&& body, Poll&& poll) {
    if (n == 0) return true;
    threads = std::max(1, std::min<int>(threads, static_cast<int>((n + grain - 1) / grain)));
    std::atomic<size_t> next{0};
    std::atomic<bool> cancel{false};
    std::exception_ptr error;
    std::mutex error_mutex;
    auto work = [&](int worker, bool polling) {
        auto last = std::chrono::steady_clock::now();
        try {
            while (!cancel.load(std::memory_order_relaxed)) {
                const size_t begin = next.fetch_add(grain);
                if (begin >= n) break;
                body(begin, std::min(n, begin + grain), worker);
                if (polling) {
                    const auto now = std::chrono::steady_clock::now();
                    if (now - last > std::chrono::milliseconds(30)) {
                        last = now;
                        if (poll()) cancel = true;
                    }
                }
            }
        } catch (...) {
            std::lock_guard<std::mutex> lock(error_mutex);
            if (!error) error = std::current_exception();
            cancel = true;
        }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work, t, false);
    work(0, true);
    for (auto& t : pool) t.join();
    if (error) std::rethrow_exception(error);
    if (!cancel && poll()) return false;
    return !cancel;
}

}  // namespace noisepaint

// Work sharing across threads. Each item is computed by exactly one thread and its result
// depends only on the item, so output is the same for any thread count.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace adaptive {

inline int resolve_thread_count(int requested) {
    if (requested > 0) return requested;
    const unsigned hw = std::thread::hardware_concurrency();
    return hw > 0 ? int(hw) : 1;
}

// Calls body(item, worker) for every item in [0, count), handing items out one at a time.
// `worker` lies in [0, threads) so callers can keep per-worker scratch and counters.
template <typename Body>
void parallel_for(int count, int threads, Body&& body) {
    threads = std::max(1, std::min(threads, count));
    if (threads == 1) {
        for (int i = 0; i < count; ++i) body(i, 0);
        return;
    }
    std::atomic<int> next{0};
    std::exception_ptr failure;
    std::mutex failure_mutex;
    auto run = [&](int worker) {
        try {
            for (int i = next.fetch_add(1); i < count; i = next.fetch_add(1)) body(i, worker);
        } catch (...) {
            std::lock_guard<std::mutex> lock(failure_mutex);
            if (!failure) failure = std::current_exception();
            next.store(count);
        }
    };
    std::vector<std::thread> pool;
    pool.reserve(threads - 1);
    for (int w = 1; w < threads; ++w) pool.emplace_back(run, w);
    run(0);
    for (std::thread& t : pool) t.join();
    if (failure) std::rethrow_exception(failure);
}

// One task run on a thread of its own beside the caller's work; finish() waits for it and passes on
// what it threw. Waited for when it goes, so that the task never outlives what it refers to (the
// caller's work may throw first: then the task's own failure is dropped).
class BesideTask {
public:
    BesideTask() = default;
    BesideTask(const BesideTask&) = delete;
    BesideTask& operator=(const BesideTask&) = delete;
    ~BesideTask() {
        if (thread_.joinable()) thread_.join();
    }
    template <typename Task>
    void start(Task&& task) {
        thread_ = std::thread([this, task = std::forward<Task>(task)]() mutable {
            try {
                task();
            } catch (...) {
                failure_ = std::current_exception();
            }
        });
    }
    void finish() {
        if (!thread_.joinable()) return;
        thread_.join();
        if (failure_) std::rethrow_exception(std::exchange(failure_, nullptr));
    }

private:
    std::thread thread_;
    std::exception_ptr failure_;
};

// Long arrays are shared out in chunks of this many items: small enough that a 10k-item array
// keeps two cores busy, large enough that handing one out costs nothing beside its work.
constexpr std::size_t chunk_items = 4096;

inline int chunk_count(std::size_t items) { return int((items + chunk_items - 1) / chunk_items); }

// The threads for a light pass over `items` (a fill, a count): a few chunks' worth stays on the
// calling thread, where starting a thread (some 20-30 us here) would cost more than it saves.
inline int threads_for_light_pass(std::size_t items, int threads) { return items >= 16 * chunk_items ? threads : 1; }

// The threads for setting up a mesh of `triangles` (triangle setup, welding, edges, adjacency): a
// small one stays on the calling thread. Measured here (2 cores) on spheres of 4k to 147k triangles:
// one thread set 9k up in 1.5 ms against 1.9 on two, they tie near 18k, two lead from 36k on.
inline int threads_for_setup(std::size_t triangles, int threads) { return triangles >= 4 * chunk_items ? threads : 1; }

// The positions of a stable counting sort of items shared out in consecutive parts: `cursor`
// holds each part's count per bucket (part p's of bucket b at p * buckets + b) and becomes where the
// part places its next item of each bucket: buckets in order and, within a bucket, parts in order,
// so every bucket keeps the items' order whatever the thread count. Returns where each bucket
// starts (buckets + 1 entries).
template <typename Count>
std::vector<Count> bucket_starts(std::vector<Count>& cursor, std::size_t parts, std::size_t buckets) {
    std::vector<Count> start(buckets + 1, 0);
    Count running = 0;
    for (std::size_t b = 0; b < buckets; ++b) {
        start[b] = running;
        for (std::size_t part = 0; part < parts; ++part) {
            Count& at = cursor[part * buckets + b];
            const Count count = at;
            at = running, running += count;
        }
    }
    start[buckets] = running;
    return start;
}

// Calls body(chunk, begin, end, worker) for each chunk [begin, end) of the items [0, items).
template <typename Body>
void parallel_for_chunks(std::size_t items, int threads, Body&& body) {
    parallel_for(chunk_count(items), threads, [&](int c, int worker) {
        const std::size_t begin = std::size_t(c) * chunk_items, end = std::min(items, begin + chunk_items);
        body(c, begin, end, worker);
    });
}

}  // namespace adaptive

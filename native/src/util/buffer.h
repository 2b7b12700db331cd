// An array allocated without initialisation: per-frame images are written whole by the
// worker that owns each row, so zero-filling them first would only cost a pass over memory.
// Per-frame buffers come from malloc, whose heap hands the previous frame's memory back without
// new page faults. Buffers meant to last many frames (the output arrays a caller reuses) are
// aligned to 2 MiB and offered to the kernel for transparent huge pages, which it fills once.
// Smaller per-frame buffers are not: there the kernel's compaction on huge-page faults cost more
// than the faults saved (1080p: 36 -> 58-85 ms a frame). From 32 MiB up they are, as glibc maps
// each such block afresh and unmaps it on free, so that every frame faulted in every 4 KiB page of
// them (a 1M-triangle mesh: 88k faults a frame, 41k with huge pages). A buffer can also borrow
// memory it does not own (a caller's reused output array).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <new>
#include <stdexcept>
#include <type_traits>
#include <utility>
#include <vector>
#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace adaptive {

namespace buffer_detail {

constexpr std::size_t huge_page = std::size_t(2) << 20;
// glibc's largest mmap threshold (DEFAULT_MMAP_THRESHOLD_MAX, 64-bit): from here malloc always maps.
constexpr std::size_t always_mapped = std::size_t(32) << 20;

inline std::size_t whole_huge_pages(std::size_t bytes) { return (bytes + huge_page - 1) / huge_page * huge_page; }

inline void* allocate_bytes(std::size_t bytes, bool long_lived) {
    if ((!long_lived && bytes < always_mapped) || bytes < huge_page) {
        void* p = std::malloc(bytes == 0 ? 1 : bytes);
        if (p == nullptr) throw std::bad_alloc();
        return p;
    }
    const std::size_t rounded = whole_huge_pages(bytes);
    void* p = std::aligned_alloc(huge_page, rounded);
    if (p == nullptr) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    madvise(p, rounded, MADV_HUGEPAGE);  // advice only: if refused, nothing changes but the faults
#endif
    return p;
}

}  // namespace buffer_detail

// Large blocks a caller keeps from frame to frame (render's `out`): a frame's large per-frame
// buffers are the blocks the frame before gave back, so that they cost neither page faults nor the
// kernel's zeroing of fresh pages again (a 1M-triangle mesh: about a quarter of its frame). Blocks
// the last frame did not take go back to the system when the next starts; a block still taken when
// the pool goes (a GeometryCache keeps triangles) is freed when given back. Safe on any thread.
class MemoryPool {
public:
    // Smaller buffers come from malloc, whose heap hands them back without faults anyway.
    static constexpr std::size_t smallest_block = std::size_t(1) << 20;

    MemoryPool() : state_(std::make_shared<State>()) {}
    ~MemoryPool() {
        std::lock_guard<std::mutex> lock(state_->mutex);
        state_->open = false;
        for (Block& b : state_->blocks)
            if (!b.taken) std::free(b.data);
        state_->blocks.clear();
    }
    MemoryPool(const MemoryPool&) = delete;
    MemoryPool& operator=(const MemoryPool&) = delete;

    // At least `bytes` (from smallest_block up), 2 MiB aligned, on transparent huge pages where the
    // kernel offers them; given back when the last copy of the pointer goes.
    std::shared_ptr<void> take(std::size_t bytes) {
        std::lock_guard<std::mutex> lock(state_->mutex);
        Block* best = nullptr;
        for (Block& b : state_->blocks)  // the smallest free block that fits, not twice too large
            if (!b.taken && b.capacity >= bytes && b.capacity <= 2 * bytes && (!best || b.capacity < best->capacity)) best = &b;
        if (best == nullptr) {
            const std::size_t capacity = buffer_detail::whole_huge_pages(bytes);
            state_->blocks.push_back({buffer_detail::allocate_bytes(capacity, true), capacity});
            best = &state_->blocks.back();
        }
        best->taken = true, best->last_frame = state_->frame;
        return std::shared_ptr<void>(best->data, [state = state_](void* data) { state->give_back(data); });
    }
    // Starts a frame: the free blocks that the frame before did not take are freed.
    void start_frame() {
        std::lock_guard<std::mutex> lock(state_->mutex);
        std::vector<Block> kept;
        for (Block& b : state_->blocks) {
            if (b.taken || b.last_frame == state_->frame) kept.push_back(b);
            else std::free(b.data);
        }
        state_->blocks.swap(kept);
        ++state_->frame;
    }
    // Bytes of the blocks it holds, taken or free.
    std::size_t held_bytes() const {
        std::lock_guard<std::mutex> lock(state_->mutex);
        std::size_t sum = 0;
        for (const Block& b : state_->blocks) sum += b.capacity;
        return sum;
    }

private:
    struct Block {
        void* data = nullptr;
        std::size_t capacity = 0;
        bool taken = false;
        std::uint64_t last_frame = 0;
    };
    struct State {
        mutable std::mutex mutex;
        std::vector<Block> blocks;
        std::uint64_t frame = 0;
        bool open = true;
        void give_back(void* data) {
            std::lock_guard<std::mutex> lock(mutex);
            if (!open) return std::free(data);
            for (Block& b : blocks)
                if (b.data == data) return void(b.taken = false);
        }
    };
    std::shared_ptr<State> state_;
};

template <typename T>
class Buffer {
    static_assert(std::is_trivial_v<T>, "Buffer holds plain numbers, left uninitialised");

public:
    Buffer() = default;
    explicit Buffer(std::size_t size) : Buffer(size, false) {}
    // From `pool` (when given, and the buffer is large enough to be worth a block).
    Buffer(std::size_t size, MemoryPool* pool) {
        if (pool && size * sizeof(T) >= MemoryPool::smallest_block) {
            block_ = pool->take(size * sizeof(T));
            data_ = static_cast<T*>(block_.get()), size_ = size;
        } else {
            Buffer(size).swap(*this);
        }
    }
    // One meant to last many frames: on transparent huge pages where the kernel offers them.
    static Buffer long_lived(std::size_t size) { return Buffer(size, true); }
    // Memory the caller keeps: written, never freed.
    static Buffer borrow(T* data, std::size_t size) {
        Buffer b;
        b.data_ = data;
        b.size_ = size;
        return b;
    }
    Buffer(Buffer&& other) noexcept { swap(other); }
    Buffer& operator=(Buffer&& other) noexcept {
        Buffer(std::move(other)).swap(*this);
        return *this;
    }
    Buffer(const Buffer&) = delete;
    Buffer& operator=(const Buffer&) = delete;
    ~Buffer() {
        if (owned_) std::free(data_);
    }  // a pool's block goes back to it with block_

    T* data() { return data_; }
    const T* data() const { return data_; }
    std::size_t size() const { return size_; }
    bool owned() const { return owned_; }
    T& operator[](std::size_t i) { return data_[i]; }
    const T& operator[](std::size_t i) const { return data_[i]; }
    T* begin() { return data_; }
    T* end() { return data_ + size_; }
    const T* begin() const { return data_; }
    const T* end() const { return data_ + size_; }
    // Hands an owned allocation over (to numpy); std::free releases it.
    T* release() {
        if (block_) throw std::logic_error("a pool's block cannot be handed over");
        T* p = data_;
        data_ = nullptr;
        size_ = 0;
        owned_ = false;
        return p;
    }

private:
    Buffer(std::size_t size, bool long_lived)
        : data_(static_cast<T*>(buffer_detail::allocate_bytes(size * sizeof(T), long_lived))), size_(size),
          owned_(true) {}
    void swap(Buffer& other) noexcept {
        std::swap(data_, other.data_);
        std::swap(size_, other.size_);
        std::swap(owned_, other.owned_);
        std::swap(block_, other.block_);
    }

    T* data_ = nullptr;
    std::size_t size_ = 0;
    bool owned_ = false;
    std::shared_ptr<void> block_;  // a MemoryPool's block, when the buffer lives in one
};

}  // namespace adaptive

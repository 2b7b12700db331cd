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
#include <cstdlib>
#include <new>
#include <type_traits>
#include <utility>
#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace adaptive {

namespace buffer_detail {

constexpr std::size_t huge_page = std::size_t(2) << 20;
// glibc's largest mmap threshold (DEFAULT_MMAP_THRESHOLD_MAX, 64-bit): from here malloc always maps.
constexpr std::size_t always_mapped = std::size_t(32) << 20;

inline void* allocate_bytes(std::size_t bytes, bool long_lived) {
    if ((!long_lived && bytes < always_mapped) || bytes < huge_page) {
        void* p = std::malloc(bytes == 0 ? 1 : bytes);
        if (p == nullptr) throw std::bad_alloc();
        return p;
    }
    const std::size_t rounded = (bytes + huge_page - 1) / huge_page * huge_page;
    void* p = std::aligned_alloc(huge_page, rounded);
    if (p == nullptr) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    madvise(p, rounded, MADV_HUGEPAGE);  // advice only: if refused, nothing changes but the faults
#endif
    return p;
}

}  // namespace buffer_detail

template <typename T>
class Buffer {
    static_assert(std::is_trivial_v<T>, "Buffer holds plain numbers, left uninitialised");

public:
    Buffer() = default;
    explicit Buffer(std::size_t size) : Buffer(size, false) {}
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
    }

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
    }

    T* data_ = nullptr;
    std::size_t size_ = 0;
    bool owned_ = false;
};

}  // namespace adaptive

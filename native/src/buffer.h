// An array allocated without initialisation: per-frame images are written whole by the
// worker that owns each row, so zero-filling them first would only cost a pass over memory.
#pragma once

#include <cstddef>
#include <memory>

namespace adaptive {

template <typename T>
class Buffer {
public:
    Buffer() = default;
    explicit Buffer(std::size_t size) : data_(new T[size]), size_(size) {}

    T* data() { return data_.get(); }
    const T* data() const { return data_.get(); }
    std::size_t size() const { return size_; }
    T& operator[](std::size_t i) { return data_[i]; }
    const T& operator[](std::size_t i) const { return data_[i]; }
    T* begin() { return data_.get(); }
    T* end() { return data_.get() + size_; }
    const T* begin() const { return data_.get(); }
    const T* end() const { return data_.get() + size_; }
    // Hands the allocation over (to numpy); delete[] frees it.
    T* release() {
        size_ = 0;
        return data_.release();
    }

private:
    std::unique_ptr<T[]> data_;
    std::size_t size_ = 0;
};

}  // namespace adaptive

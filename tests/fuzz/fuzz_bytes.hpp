// Front-to-back reading of a fuzzer's input, and the matching writer the corpus generator uses,
// so seeds made by our own encoders land exactly where the targets read them. Reading past the
// end gives zeros: every input is a valid (if short) program for a target.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace plumb::fuzz {

class ByteReader {
  public:
    ByteReader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

    bool empty() const { return pos_ >= size_; }
    std::size_t left() const { return pos_ < size_ ? size_ - pos_ : 0; }

    template <class T>
    T take() {
        T v{};
        const std::size_t n = left() < sizeof(T) ? left() : sizeof(T);
        if (n > 0) std::memcpy(&v, data_ + pos_, n);
        pos_ += sizeof(T);
        return v;
    }
    std::uint8_t u8() { return take<std::uint8_t>(); }
    std::uint16_t u16() { return take<std::uint16_t>(); }
    std::uint32_t u32() { return take<std::uint32_t>(); }
    std::int64_t i64() { return take<std::int64_t>(); }
    float f32() { return take<float>(); }
    double f64() { return take<double>(); }
    // Up to n bytes (fewer at the end).
    std::vector<std::uint8_t> bytes(std::size_t n) {
        const std::size_t k = n < left() ? n : left();
        std::vector<std::uint8_t> out(data_ + (pos_ < size_ ? pos_ : size_),
                                      data_ + (pos_ < size_ ? pos_ : size_) + k);
        pos_ += n;
        return out;
    }
    // Everything not read yet.
    std::vector<std::uint8_t> rest() { return bytes(left()); }

  private:
    const std::uint8_t* data_;
    std::size_t size_;
    std::size_t pos_ = 0;
};

class ByteWriter {
  public:
    template <class T>
    ByteWriter& put(T v) {
        const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
        bytes_.insert(bytes_.end(), p, p + sizeof(T));
        return *this;
    }
    ByteWriter& raw(const std::vector<std::uint8_t>& b) {
        bytes_.insert(bytes_.end(), b.begin(), b.end());
        return *this;
    }
    ByteWriter& text(const std::string& s) {
        bytes_.insert(bytes_.end(), s.begin(), s.end());
        return *this;
    }
    const std::vector<std::uint8_t>& bytes() const { return bytes_; }

  private:
    std::vector<std::uint8_t> bytes_;
};

}  // namespace plumb::fuzz

// A minimal `expected`-style result for config and I/O: a value, or a message a user can act
// on. (C++17 has no std::expected.)
#pragma once

#include <optional>
#include <string>
#include <utility>

namespace plumb::io {

struct Error {
    std::string message;
};

template <class T>
class Expected {
  public:
    Expected(T value) : value_(std::move(value)) {}              // NOLINT: implicit by design
    Expected(Error error) : error_(std::move(error.message)) {}  // NOLINT: implicit by design

    bool ok() const { return value_.has_value(); }
    explicit operator bool() const { return ok(); }
    const T& value() const& { return *value_; }
    T& value() & { return *value_; }
    T&& value() && { return std::move(*value_); }
    const T& operator*() const& { return *value_; }
    T& operator*() & { return *value_; }
    const T* operator->() const { return &*value_; }
    T* operator->() { return &*value_; }
    const std::string& error() const { return error_; }

  private:
    std::optional<T> value_;
    std::string error_;
};

// For operations that return nothing but may fail.
struct Ok {};
using Status = Expected<Ok>;

}  // namespace plumb::io

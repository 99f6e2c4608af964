// A base for the scripted Sources of the io tests: a subclass writes next() and may record into
// diag_; the description and the diagnostics accessor are here.
#pragma once

#include <string>
#include <utility>

#include "plumb/io/source.hpp"

namespace plumb::test {

class TestSource : public io::Source {
  public:
    explicit TestSource(std::string description) : description_(std::move(description)) {}
    const io::Diagnostics& diagnostics() const override { return diag_; }
    std::string describe() const override { return description_; }

  protected:
    io::Diagnostics diag_;

  private:
    std::string description_;
};

}  // namespace plumb::test

// A publisher-side sink that writes one file: it owns the FILE*, flushes it when the run
// finishes and closes it with the sink. TrajectorySink and TimingSink are its two kinds.
#pragma once

#include <cstdio>

#include "plumb/service/pipeline.hpp"

namespace plumb::service {

class FileSink : public OutputSink {
  public:
    ~FileSink() override {
        if (file_ != nullptr) std::fclose(file_);
    }
    FileSink(const FileSink&) = delete;
    FileSink& operator=(const FileSink&) = delete;
    void finish(const CountersSnapshot& counters) override {
        static_cast<void>(counters);
        std::fflush(file_);
    }

  protected:
    explicit FileSink(std::FILE* file) : file_(file) {}
    std::FILE* file_;
};

}  // namespace plumb::service

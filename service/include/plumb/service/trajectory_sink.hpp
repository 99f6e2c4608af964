// Appends every published pose to a TUM file (service.trajectory_path), line for line what
// `plumb replay` writes in trajectory.tum, so a live run can be compared with a replay.
#pragma once

#include <cstdio>
#include <string>

#include "plumb/io/expected.hpp"
#include "plumb/service/file_sink.hpp"

namespace plumb::service {

class TrajectorySink final : public FileSink {
  public:
    // Opens `path` for appending; writes replay's header line when the file is new or empty.
    static io::Expected<std::unique_ptr<TrajectorySink>> open(const std::string& path);
    void publish(const OutputRecord& record, const PublishInfo& info) override;
    std::uint64_t written() const { return written_; }

  private:
    explicit TrajectorySink(std::FILE* f) : FileSink(f) {}
    std::uint64_t written_ = 0;
};

}  // namespace plumb::service

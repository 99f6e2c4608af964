// A scratch directory of this test process's own (ctest runs the cases of one binary in parallel
// processes), created empty and removed afterwards, and a writer of small text files in it.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace plumb::test {

class TempDir {
  public:
    // <tmp>/plumb_<stem>_<pid>, emptied first.
    explicit TempDir(const std::string& stem)
        : path_(std::filesystem::temp_directory_path() /
                ("plumb_" + stem + "_" + std::to_string(::getpid()))) {
        std::filesystem::remove_all(path_);
        std::filesystem::create_directories(path_);
    }
    ~TempDir() {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
    }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;

    const std::filesystem::path& path() const { return path_; }
    // The path of `name` inside the directory (not created).
    std::string operator/(const std::string& name) const { return (path_ / name).string(); }

    // Writes `text` to `name` (folders created as needed); returns the file's path.
    std::string write(const std::string& name, const std::string& text) const {
        const std::filesystem::path p = path_ / name;
        std::filesystem::create_directories(p.parent_path());
        std::ofstream(p, std::ios::binary) << text;
        return p.string();
    }

  private:
    std::filesystem::path path_;
};

}  // namespace plumb::test

// MCAP files through our container reader (io/src/bag/mcap_reader.cpp): the input is a whole
// file (in an in-memory file), with MCAP's magic put in front when it lacks it so that every
// input reaches the MCAP records; opened (summary, or the linear scan when the summary is
// missing or damaged) and every message visited. Damage is an error from open() or visit(),
// never a crash. CDR payloads are not decoded here: they go to Cyclone (tests/fuzz/dds_fuzz).
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <string>

#include "plumb/io/bag.hpp"

using namespace plumb;

namespace {
constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

bool write_all(int fd, const std::uint8_t* data, std::size_t size) {
    std::size_t done = 0;
    while (done < size) {
        const ssize_t n = ::write(fd, data + done, size - done);
        if (n <= 0) return false;
        done += static_cast<std::size_t>(n);
    }
    return true;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const int fd = ::memfd_create("plumb_mcap_fuzz", 0);
    if (fd < 0) return 0;
    const bool has_magic = size >= 8 && std::memcmp(data, kMagic, 8) == 0;
    if ((has_magic || write_all(fd, kMagic, 8)) && write_all(fd, data, size)) {
        const std::string path = "/proc/self/fd/" + std::to_string(fd);
        auto bag = io::BagReader::open(path, true);
        if (bag) {
            std::uint64_t bytes = 0;
            (void)bag->topics();
            (void)bag->visit({}, [&](const io::BagMessage& m) {
                bytes += m.raw().size() + m.topic().size();
                return true;
            });
        }
    }
    ::close(fd);
    return 0;
}

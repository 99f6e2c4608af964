// The trajectory readers `plumb eval` uses: one selector byte (TUM, KITTI, EuRoC), then the
// file's text. A read either fails with a message or gives finite poses with unit quaternions
// in non-decreasing time.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "plumb/io/trajectory_io.hpp"

using namespace plumb;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    std::istringstream in(std::string(reinterpret_cast<const char*>(data) + 1, size - 1));
    io::Expected<io::Trajectory> t = io::Error{"unused"};
    switch (data[0] % 3) {
        case 0:
            t = io::read_tum(in, "fuzz.tum");
            break;
        case 1:
            t = io::read_kitti(in, "fuzz.kitti");
            break;
        default:
            t = io::read_euroc(in, "fuzz.csv");
            break;
    }
    if (!t) {
        if (t.error().empty()) std::abort();
        return 0;
    }
    double last_s = -INFINITY;
    for (const io::StampedPose& p : *t) {
        if (!std::isfinite(p.stamp_s) || p.stamp_s < last_s || !p.pos_m.allFinite() ||
            std::abs(p.q.norm() - 1.0) > 1e-9) {
            std::abort();
        }
        last_s = p.stamp_s;
    }
    return 0;
}

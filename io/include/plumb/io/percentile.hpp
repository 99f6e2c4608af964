// Percentile with linear interpolation between the closest ranks (NumPy's default), the one
// definition the daemon's latency statistics, replay's timing summary and the tools use.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace plumb::io {

// q in [0, 1] of an ascending sample; 0 for an empty one.
inline double percentile_of_sorted(const std::vector<double>& v, double q) {
    if (v.empty()) return 0.0;
    const double pos = q * static_cast<double>(v.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(pos));
    const std::size_t hi = std::min(lo + 1, v.size() - 1);
    return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// The same of any sample, on a copy: the caller's order is kept.
inline double percentile(std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    return percentile_of_sorted(v, q);
}

}  // namespace plumb::io

// Percentile with linear interpolation between the closest ranks (NumPy's default), the one
// definition the daemon's latency statistics, replay's timing summary and the tools use.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace plumb::io {

// q in [0, 1]; 0 for an empty sample. Sorts `v` (no allocation).
inline double percentile_sorting(std::vector<double>& v, double q) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const double pos = q * static_cast<double>(v.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(pos));
    const std::size_t hi = std::min(lo + 1, v.size() - 1);
    return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// The same on a copy: the caller's order is kept.
inline double percentile(std::vector<double> v, double q) { return percentile_sorting(v, q); }

}  // namespace plumb::io

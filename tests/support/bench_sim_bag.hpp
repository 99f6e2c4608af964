// A simulated drive written once per test binary into a directory of its own, for the tests
// that replay or score it.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "plumb/bench/write_bag.hpp"
#include "support/bench_files.hpp"

namespace plumb::bench::test {

struct SimulatedBag {
    std::string dir;  // temp/<dir_name>_<pid>
    std::string bag;
    std::string gt;  // its ground truth as TUM
    sim::SimSummary summary;
};

// Writes `spec` to temp/<dir_name>_<pid>/<file>; a failure is a test failure.
inline SimulatedBag simulated_bag(const std::string& dir_name, const std::string& file,
                                  const sim::SimSpec& spec) {
    SimulatedBag s;
    s.dir = fresh_temp_dir(dir_name);
    s.bag = s.dir + "/" + file;
    auto summary = simulate_to_bag(spec, s.bag);
    EXPECT_TRUE(summary.ok()) << summary.error();
    if (summary) s.summary = *summary;
    s.gt = ground_truth_path(s.bag);
    return s;
}

}  // namespace plumb::bench::test

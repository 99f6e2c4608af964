// A simulated drive written once per test binary into a directory of its own, for the tests
// that replay or score it.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "plumb/bench/replay.hpp"
#include "plumb/bench/write_bag.hpp"
#include "plumb/io/bag_source.hpp"
#include "plumb/io/config.hpp"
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

// Replays `bag` with `config` (loaded from `config_path`) into bag.dir/<name>, scored against its
// ground truth; a failure is a test failure and gives an empty summary.
inline ReplaySummary replay_simulated(const SimulatedBag& bag, const io::PlumbConfig& config,
                                      const std::string& config_path, const std::string& name) {
    auto source = io::BagSource::open(bag.bag, config);
    EXPECT_TRUE(source.ok()) << source.error();
    if (!source.ok()) return {};
    ReplayOptions opt;
    opt.input_path = bag.bag;
    opt.config_path = config_path;
    opt.out_dir = bag.dir + "/" + name;
    opt.gt_path = bag.gt;
    opt.progress = false;
    auto result = run_replay(**source, config, opt);
    EXPECT_TRUE(result.ok()) << result.error();
    return result.ok() ? *result : ReplaySummary{};
}

}  // namespace plumb::bench::test

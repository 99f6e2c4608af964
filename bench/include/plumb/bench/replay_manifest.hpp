// The run manifest of `plumb replay` (manifest.json): what ran (binary, config and input
// hashes, layout), what happened (counts, rejections, initialisation, health events, modifiers)
// and how well (the evaluation), for admission and the study's audits.
#pragma once

#include <string>
#include <vector>

#include "plumb/bench/eval.hpp"
#include "plumb/bench/replay.hpp"
#include "plumb/core/estimator.hpp"
#include "plumb/io/config.hpp"
#include "plumb/service/any_estimator.hpp"

namespace plumb::bench {

struct ManifestInputs {
    const ReplaySummary* summary = nullptr;
    const service::AnyEstimator* estimator = nullptr;  // after the run
    const io::PlumbConfig* config = nullptr;
    const ReplayOptions* options = nullptr;
    std::string source;  // the source's describe()
    const std::vector<std::string>* rejection_messages = nullptr;
    const EvalResult* eval = nullptr;  // read when summary->has_eval
    std::string gt_used;               // the ground truth scored against
};

// The manifest as indented JSON.
std::string manifest_json(const ManifestInputs& in);

}  // namespace plumb::bench

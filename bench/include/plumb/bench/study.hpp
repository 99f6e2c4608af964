// Campaigns for the study protocol (DESIGN.md §6): a YAML campaign file expands into a
// deterministic job list (layout x sequence x modifier x repeat); each job is one `plumb replay`
// subprocess writing RESULTS/<job-id>/. Then admission (hashes, paired frame counts, host sleep,
// structural audits), the runtime audit over scans.csv, and the Markdown report.
#pragma once

// One header per concept under plumb/bench/study/; this one includes them all.
#include "plumb/bench/study/admission.hpp"
#include "plumb/bench/study/campaign.hpp"
#include "plumb/bench/study/report.hpp"
#include "plumb/bench/study/run.hpp"
#include "plumb/bench/study/runtime_audit.hpp"
#include "plumb/bench/study/slurm.hpp"

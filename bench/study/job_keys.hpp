// The keys of a job (id, sequence, modifier, layout, repeat) from its jobs.csv row onto the
// record the admission or the runtime audit keeps of it. Private to plumb_bench_study.
#pragma once

#include "plumb/bench/study/run.hpp"

namespace plumb::bench {

template <class Run>
void copy_job_keys(const JobsCsvRow& row, Run* run) {
    run->id = row.id;
    run->sequence = row.sequence;
    run->modifier = row.modifier;
    run->layout = row.layout;
    run->repeat = row.repeat;
}

}  // namespace plumb::bench

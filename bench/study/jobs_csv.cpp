// jobs.csv, the runner's record of every job (run.cpp writes it): read back for the admission,
// the runtime audit and the report.
#include <cstdlib>
#include <fstream>

#include "plumb/bench/csv.hpp"
#include "plumb/bench/study/run.hpp"

namespace plumb::bench {

io::Expected<std::vector<JobsCsvRow>> read_jobs_csv(const std::string& path) {
    std::ifstream in(path);
    if (!in) return io::Error{"cannot open " + path + " (run the campaign first)"};
    std::string line;
    if (!std::getline(in, line)) return io::Error{path + ": empty"};
    const auto header = split_csv(line);
    const std::vector<std::string> want = {
        "id",        "sequence", "modifier",       "layout",  "repeat", "status",
        "exit_code", "wall_s",   "sleep_growth_s", "outcome", "dir"};
    if (header != want) return io::Error{path + ":1: unexpected header"};
    std::vector<JobsCsvRow> rows;
    int n = 1;
    while (std::getline(in, line)) {
        ++n;
        if (line.empty()) continue;
        const auto c = split_csv(line);
        if (c.size() != want.size()) {
            return io::Error{path + ":" + std::to_string(n) + ": expected 11 columns"};
        }
        JobsCsvRow r;
        r.id = c[0];
        r.sequence = c[1];
        r.modifier = c[2];
        r.layout = c[3];
        r.repeat = std::atoi(c[4].c_str());
        r.status = c[5];
        r.exit_code = std::atoi(c[6].c_str());
        r.wall_s = to_double(c[7]);
        r.sleep_known = !c[8].empty();
        r.sleep_growth_s = r.sleep_known ? to_double(c[8]) : 0.0;
        r.outcome = c[9];
        r.dir = c[10];
        rows.push_back(r);
    }
    return rows;
}

}  // namespace plumb::bench

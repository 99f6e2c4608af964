// Paired statistics (DESIGN.md §6): pairing by sequence, the `sequence,value` CSV, TOST on log
// ratios, the Wilcoxon signed-rank test and the factorial interaction.
#include "plumb/bench/stats.hpp"

#include <algorithm>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <numeric>
#include <sstream>
#include <unordered_map>

namespace plumb::bench {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string trim(const std::string& s) {
    const auto first = s.find_first_not_of(" \t\r");
    if (first == std::string::npos) return "";
    const auto last = s.find_last_not_of(" \t\r");
    return s.substr(first, last - first + 1);
}

std::vector<std::string> split_commas(const std::string& line) {
    std::vector<std::string> fields;
    std::size_t start = 0;
    while (true) {
        const auto comma = line.find(',', start);
        fields.push_back(trim(line.substr(start, comma - start)));
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
    return fields;
}

std::string number_text(double v) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
}

}  // namespace

io::Expected<PairedTable> pair_by_sequence(const std::vector<SampleSet>& sets, ValueRule rule) {
    PairedTable table;
    if (sets.empty()) return table;
    // Per set: sequence -> index of its value.
    std::vector<std::unordered_map<std::string, std::size_t>> index(sets.size());
    std::vector<std::string> order;  // first appearance over all sets
    std::unordered_map<std::string, bool> seen;
    for (std::size_t s = 0; s < sets.size(); ++s) {
        table.labels.push_back(sets[s].label);
        for (std::size_t i = 0; i < sets[s].values.size(); ++i) {
            const std::string& name = sets[s].values[i].sequence;
            if (!index[s].emplace(name, i).second) {
                return io::Error{sets[s].label + ": sequence '" + name + "' appears twice"};
            }
            if (seen.emplace(name, true).second) order.push_back(name);
        }
    }
    table.columns.assign(sets.size(), {});
    for (const std::string& name : order) {
        UnpairedSequence missing{name, {}};
        for (std::size_t s = 0; s < sets.size(); ++s) {
            if (index[s].count(name) == 0) missing.missing_from.push_back(sets[s].label);
        }
        if (!missing.missing_from.empty()) {
            table.unpaired.push_back(std::move(missing));
            continue;
        }
        bool keep = true;
        for (std::size_t s = 0; s < sets.size(); ++s) {
            const double v = sets[s].values[index[s].at(name)].value;
            const char* reason = nullptr;
            if (!std::isfinite(v)) {
                reason = "non-finite";
            } else if (rule == ValueRule::kPositiveFinite && !(v > 0.0)) {
                reason = "not positive";
            }
            if (reason != nullptr) {
                table.excluded.push_back({name, sets[s].label, v, reason});
                keep = false;
            }
        }
        if (!keep) continue;
        table.sequences.push_back(name);
        for (std::size_t s = 0; s < sets.size(); ++s) {
            table.columns[s].push_back(sets[s].values[index[s].at(name)].value);
        }
    }
    return table;
}

io::Expected<std::vector<NamedValue>> parse_sequence_csv(const std::string& text,
                                                         const std::string& source_name) {
    std::vector<NamedValue> rows;
    std::unordered_map<std::string, int> line_of;
    std::istringstream in(text);
    std::string raw;
    int line_no = 0;
    bool have_header = false;
    while (std::getline(in, raw)) {
        ++line_no;
        const std::string line = trim(raw);
        if (line.empty() || line[0] == '#') continue;
        const std::string where = source_name + ":" + std::to_string(line_no) + ": ";
        const auto fields = split_commas(line);
        if (!have_header) {
            if (fields.size() != 2 || fields[0] != "sequence" || fields[1] != "value") {
                return io::Error{where + "expected the header 'sequence,value', got '" + line +
                                 "'"};
            }
            have_header = true;
            continue;
        }
        if (fields.size() != 2) {
            return io::Error{where + "expected 2 fields (sequence,value), got " +
                             std::to_string(fields.size())};
        }
        if (fields[0].empty()) return io::Error{where + "empty sequence name"};
        const std::string& value_text = fields[1];
        // strtod overflow gives +-HUGE_VAL, which later counts as non-finite with a reason.
        char* end = nullptr;
        const double v = std::strtod(value_text.c_str(), &end);
        if (value_text.empty() || end != value_text.c_str() + value_text.size()) {
            return io::Error{where + "value '" + value_text + "' is not a number"};
        }
        if (const auto [it, inserted] = line_of.emplace(fields[0], line_no); !inserted) {
            return io::Error{where + "sequence '" + fields[0] + "' already on line " +
                             std::to_string(it->second)};
        }
        rows.push_back({fields[0], v, line_no});
    }
    if (!have_header) return io::Error{source_name + ": no header line 'sequence,value'"};
    return rows;
}

io::Expected<std::vector<NamedValue>> read_sequence_csv(const std::string& path) {
    std::ifstream file(path, std::ios::binary);
    if (!file) return io::Error{"cannot open " + path};
    std::ostringstream text;
    text << file.rdbuf();
    if (file.bad()) return io::Error{"cannot read " + path};
    return parse_sequence_csv(text.str(), path);
}

Summary summarize(const std::vector<double>& x) {
    Summary s;
    s.n = x.size();
    if (x.empty()) {
        s.mean = s.sd = s.median = s.min = s.max = kNaN;
        return s;
    }
    // Two passes: the mean, then squared deviations from it (no cancellation).
    s.mean = std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(s.n);
    double ss = 0.0;
    for (double v : x) ss += (v - s.mean) * (v - s.mean);
    s.sd = s.n >= 2 ? std::sqrt(ss / static_cast<double>(s.n - 1)) : kNaN;
    std::vector<double> sorted = x;
    std::sort(sorted.begin(), sorted.end());
    const std::size_t h = s.n / 2;
    s.median = s.n % 2 == 1 ? sorted[h] : 0.5 * (sorted[h - 1] + sorted[h]);
    s.min = sorted.front();
    s.max = sorted.back();
    return s;
}

double log_ratio_to_pct(double log_ratio) { return 100.0 * std::expm1(log_ratio); }

io::Expected<TostResult> tost_log_ratio(const std::vector<double>& a, const std::vector<double>& b,
                                        const TostOptions& options) {
    if (a.size() != b.size()) {
        return io::Error{"TOST needs paired samples: " + std::to_string(a.size()) + " vs " +
                         std::to_string(b.size()) + " values"};
    }
    if (a.size() < 2) {
        return io::Error{"TOST needs at least 2 pairs, got " + std::to_string(a.size())};
    }
    if (!(options.margin > 0.0) || !std::isfinite(options.margin)) {
        return io::Error{"TOST margin must be a positive number, got " +
                         number_text(options.margin)};
    }
    if (!(options.ci_level > 0.0 && options.ci_level < 1.0)) {
        return io::Error{"CI level must lie in (0, 1), got " + number_text(options.ci_level)};
    }
    std::vector<double> d(a.size());
    std::vector<double> diff(a.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        if (!(a[i] > 0.0 && b[i] > 0.0 && std::isfinite(a[i]) && std::isfinite(b[i]))) {
            return io::Error{"log ratio needs positive finite values, pair " + std::to_string(i) +
                             " is (" + number_text(a[i]) + ", " + number_text(b[i]) + ")"};
        }
        d[i] = std::log(b[i] / a[i]);
        diff[i] = b[i] - a[i];
    }

    TostResult r;
    r.n = d.size();
    r.margin = options.margin;
    r.ci_level = options.ci_level;
    r.bound_lower_log = std::log(1.0 / (1.0 + options.margin));
    r.bound_upper_log = std::log1p(options.margin);
    r.log_ratio = summarize(d);
    r.diff_m = summarize(diff);
    r.dof = static_cast<double>(r.n - 1);
    r.se_log = r.log_ratio.sd / std::sqrt(static_cast<double>(r.n));
    const double mean = r.log_ratio.mean;
    const double alpha = 0.5 * (1.0 - options.ci_level);
    double half_width = 0.0;
    if (r.se_log > 0.0) {
        const boost::math::students_t_distribution<double> t_dist(r.dof);
        r.t_lower = (mean - r.bound_lower_log) / r.se_log;
        r.t_upper = (mean - r.bound_upper_log) / r.se_log;
        // Upper tail through the complement keeps small p-values accurate.
        r.p_lower = boost::math::cdf(boost::math::complement(t_dist, r.t_lower));
        r.p_upper = boost::math::cdf(t_dist, r.t_upper);
        half_width = boost::math::quantile(boost::math::complement(t_dist, alpha)) * r.se_log;
    } else {
        // Every pair has the same ratio: no spread, so each one-sided test is decided outright.
        r.t_lower = mean > r.bound_lower_log ? kInf : -kInf;
        r.t_upper = mean < r.bound_upper_log ? -kInf : kInf;
        r.p_lower = mean > r.bound_lower_log ? 0.0 : 1.0;
        r.p_upper = mean < r.bound_upper_log ? 0.0 : 1.0;
    }
    r.p = std::max(r.p_lower, r.p_upper);
    r.equivalent = r.p < alpha;
    r.mean_effect_pct = log_ratio_to_pct(mean);
    r.ci_lo_pct = log_ratio_to_pct(mean - half_width);
    r.ci_hi_pct = log_ratio_to_pct(mean + half_width);
    r.median_effect_pct = log_ratio_to_pct(r.log_ratio.median);
    r.min_effect_pct = log_ratio_to_pct(r.log_ratio.min);
    r.max_effect_pct = log_ratio_to_pct(r.log_ratio.max);
    return r;
}

const char* to_string(WilcoxonMethod method) {
    return method == WilcoxonMethod::kExact ? "exact" : "normal";
}

io::Expected<WilcoxonResult> wilcoxon_signed_rank(const std::vector<double>& d,
                                                  const WilcoxonOptions& options) {
    if (options.exact_max_n > kWilcoxonExactLimit) {
        return io::Error{
            "exact Wilcoxon is limited to n <= " + std::to_string(kWilcoxonExactLimit) +
            ", asked for " + std::to_string(options.exact_max_n)};
    }
    WilcoxonResult r;
    r.n_total = d.size();
    std::vector<double> nonzero;
    for (std::size_t i = 0; i < d.size(); ++i) {
        if (!std::isfinite(d[i])) {
            return io::Error{"difference " + std::to_string(i) + " is not finite (" +
                             number_text(d[i]) + ")"};
        }
        if (d[i] == 0.0) {
            ++r.n_zero;
        } else {
            nonzero.push_back(d[i]);
        }
    }
    r.d = summarize(d);
    r.n = nonzero.size();
    if (r.n == 0) {
        return io::Error{d.empty()
                             ? std::string("no differences to test")
                             : "all " + std::to_string(d.size()) +
                                   " differences are zero: the signed-rank test is undefined"};
    }

    // Midranks of |d|, doubled so they are integers: a tie group over sorted positions i..j
    // (1-based) has rank (i + j) / 2.
    std::vector<std::size_t> order(r.n);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
        return std::fabs(nonzero[x]) < std::fabs(nonzero[y]);
    });
    std::vector<std::uint64_t> rank2(r.n);
    double tie_term = 0.0;  // sum t (t^2 - 1) over tie groups
    for (std::size_t i = 0; i < r.n;) {
        std::size_t j = i;
        while (j + 1 < r.n && std::fabs(nonzero[order[j + 1]]) == std::fabs(nonzero[order[i]])) {
            ++j;
        }
        const std::uint64_t doubled = (i + 1) + (j + 1);
        for (std::size_t k = i; k <= j; ++k) rank2[order[k]] = doubled;
        const auto t = static_cast<double>(j - i + 1);
        if (j > i) {
            ++r.tie_groups;
            tie_term += t * (t * t - 1.0);
        }
        i = j + 1;
    }
    r.ties = r.tie_groups > 0;
    std::uint64_t w2_plus = 0;
    std::uint64_t w2_total = 0;
    for (std::size_t i = 0; i < r.n; ++i) {
        w2_total += rank2[i];
        if (nonzero[i] > 0.0) w2_plus += rank2[i];
    }
    r.w_plus = 0.5 * static_cast<double>(w2_plus);
    r.w_minus = 0.5 * static_cast<double>(w2_total - w2_plus);
    r.statistic = std::min(r.w_plus, r.w_minus);

    const auto n = static_cast<double>(r.n);
    if (r.n <= options.exact_max_n) {
        r.method = WilcoxonMethod::kExact;
        // counts[s]: sign assignments whose doubled positive rank sum is s. Integers, so the
        // tails are exact until the final division (2^60 still fits in 64 bits).
        std::vector<std::uint64_t> counts(w2_total + 1, 0);
        counts[0] = 1;
        std::uint64_t reach = 0;
        for (std::size_t i = 0; i < r.n; ++i) {
            reach += rank2[i];
            for (std::uint64_t s = reach; s >= rank2[i]; --s) counts[s] += counts[s - rank2[i]];
        }
        std::uint64_t below = 0;  // W+ <= observed
        std::uint64_t above = 0;  // W+ >= observed
        for (std::uint64_t s = 0; s <= w2_total; ++s) {
            if (s <= w2_plus) below += counts[s];
            if (s >= w2_plus) above += counts[s];
        }
        const double total = std::ldexp(1.0, static_cast<int>(r.n));
        const double tail = static_cast<double>(std::min(below, above)) / total;
        r.p = std::min(1.0, 2.0 * tail);
    } else {
        r.method = WilcoxonMethod::kNormal;
        const double mean = n * (n + 1.0) / 4.0;
        const double sd = std::sqrt((n * (n + 1.0) * (2.0 * n + 1.0) - 0.5 * tie_term) / 24.0);
        const double diff = r.statistic - mean;
        const double correction = !options.continuity_correction ? 0.0
                                  : diff > 0                     ? 0.5
                                  : diff < 0                     ? -0.5
                                                                 : 0.0;
        r.z = (diff - correction) / sd;
        const boost::math::normal_distribution<double> normal;
        r.p =
            std::min(1.0, 2.0 * boost::math::cdf(boost::math::complement(normal, std::fabs(r.z))));
    }
    return r;
}

io::Expected<InteractionResult> factorial_interaction(const std::vector<std::string>& sequences,
                                                      const std::vector<double>& online,
                                                      const std::vector<double>& fix_g,
                                                      const std::vector<double>& fix_ba,
                                                      const std::vector<double>& fix_g_ba,
                                                      const WilcoxonOptions& options) {
    const std::size_t n = sequences.size();
    if (online.size() != n || fix_g.size() != n || fix_ba.size() != n || fix_g_ba.size() != n) {
        return io::Error{"interaction needs four aligned columns of " + std::to_string(n) +
                         " values"};
    }
    if (n < 2) {
        return io::Error{"interaction needs at least 2 sequences, got " + std::to_string(n)};
    }
    InteractionResult r;
    r.sequences = sequences;
    std::vector<double> dg(n);
    std::vector<double> dba(n);
    std::vector<double> dgba(n);
    for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(online[i]) || !std::isfinite(fix_g[i]) || !std::isfinite(fix_ba[i]) ||
            !std::isfinite(fix_g_ba[i])) {
            return io::Error{"sequence '" + sequences[i] + "' has a non-finite value"};
        }
        dg[i] = fix_g[i] - online[i];
        dba[i] = fix_ba[i] - online[i];
        dgba[i] = fix_g_ba[i] - online[i];
        r.interaction.push_back(dgba[i] - dg[i] - dba[i]);
    }
    r.interaction_summary = summarize(r.interaction);
    r.delta_g = summarize(dg);
    r.delta_ba = summarize(dba);
    r.delta_gba = summarize(dgba);
    auto w = wilcoxon_signed_rank(r.interaction, options);
    if (!w) return io::Error{"interaction: " + w.error()};
    r.wilcoxon = *w;
    return r;
}

}  // namespace plumb::bench

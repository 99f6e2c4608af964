// The cells of the report's tables: what a modifier's flags do, paired effects of a treatment
// cell against a baseline cell, outcome counts, TOST and interaction rows.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <sstream>

#include "plumb/io/modifiers.hpp"
#include "report_parts.hpp"

namespace plumb::bench::report {

std::string fmt(const char* f, double x) {
    char b[64];
    std::snprintf(b, sizeof(b), f, x);
    return b;
}

std::string pct(double x) { return fmt("%+.2f%%", x); }

std::string p_text(double p) { return p < 1e-4 ? "<1e-4" : fmt("%.4f", p); }

std::string join(const std::vector<std::string>& v, const char* sep) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
    return s;
}

// ---- What each modifier does, read from its replay flags ----

ModifierInfo modifier_info(const StudyModifier& m) {
    ModifierInfo info;
    info.name = m.name;
    info.args_text = join(m.args, " ");
    std::vector<std::string> no_dropout, no_factor;
    for (std::size_t i = 0; i < m.args.size(); ++i) {
        const std::string& a = m.args[i];
        const std::string v = i + 1 < m.args.size() ? m.args[i + 1] : "";
        if (a == "--dropout") {
            if (auto d = io::parse_dropout(v); d) {
                info.has_dropout = true;
                info.gap_s = d->gap_s;
                info.period_s = d->period_s;
            }
            no_factor.insert(no_factor.end(), {a, v});
            ++i;
            continue;
        }
        if (a == "--set" && (v == kFactorEnabled || v.rfind(kFactorSigma, 0) == 0 ||
                             v.rfind("estimator.direction_factor.", 0) == 0)) {
            if (v == kFactorEnabled) info.factor_on = true;
            if (v.rfind(kFactorSigma, 0) == 0) info.sigma_deg = v.substr(std::strlen(kFactorSigma));
            no_dropout.insert(no_dropout.end(), {a, v});
            ++i;
            continue;
        }
        no_dropout.push_back(a);
        no_factor.push_back(a);
    }
    info.rest_no_dropout = join(no_dropout, " ");
    info.rest_no_factor = join(no_factor, " ");
    return info;
}

// ---- Paired effects of a treatment cell against a baseline cell ----

// A run whose metrics enter the pairs: admitted, scored, outcome ok or A (kept, counted).
bool accuracy_run(const AdmittedRun& r) {
    return r.admitted && r.has_eval && (r.outcome == "ok" || r.outcome == "A") &&
           std::isfinite(r.ate_rmse_m) && r.ate_rmse_m > 0.0 && std::isfinite(r.rmse_z_m) &&
           r.rmse_z_m > 0.0;
}

double metric_of(const AdmittedRun& r, CampaignMetric m) {
    return m == CampaignMetric::kAte ? r.ate_rmse_m : r.rmse_z_m;
}

// Paired by sequence (median over repeats of a cell), like campaign_stats, but an n of 1 still
// shows its one ratio: the boundary table has one sequence per motion class.
Effect paired_effect(const std::vector<const AdmittedRun*>& baseline,
                     const std::vector<const AdmittedRun*>& treatment, CampaignMetric metric,
                     double margin) {
    std::map<std::string, std::vector<double>> a, b;
    for (const auto* r : baseline) {
        if (accuracy_run(*r)) a[r->sequence].push_back(metric_of(*r, metric));
    }
    for (const auto* r : treatment) {
        if (accuracy_run(*r)) b[r->sequence].push_back(metric_of(*r, metric));
    }
    std::vector<double> va, vb;
    for (const auto& [seq, reps] : a) {
        const auto it = b.find(seq);
        if (it == b.end()) continue;
        va.push_back(summarize(reps).median);
        vb.push_back(summarize(it->second).median);
    }
    Effect e;
    e.n = va.size();
    if (e.n == 0) {
        e.why = "no sequence with accuracy values in both cells";
    } else if (e.n == 1) {
        e.single_pct = 100.0 * (vb[0] / va[0] - 1.0);
        e.single_diff_m = vb[0] - va[0];
    } else {
        TostOptions opt;
        opt.margin = margin;
        auto t = tost_log_ratio(va, vb, opt);
        if (t) {
            e.has_tost = true;
            e.tost = *t;
        } else {
            e.why = t.error();
        }
    }
    return e;
}

// "mean | 90% CI | p | verdict": four table cells.
std::string effect_cells(const Effect& e) {
    if (e.has_tost) {
        const TostResult& t = e.tost;
        return pct(t.mean_effect_pct) + " | [" + pct(t.ci_lo_pct) + ", " + pct(t.ci_hi_pct) +
               "] | " + p_text(t.p) + " | " + (t.equivalent ? "equivalent" : "not equivalent");
    }
    if (e.n == 1) return pct(e.single_pct) + " | - | - | n=1, no test";
    return "- | - | - | " + e.why;
}

Within within_margin(const Effect& e, double margin) {
    if (e.has_tost) return e.tost.equivalent ? Within::kYes : Within::kNo;
    if (e.n == 1) {
        const double lr = std::log1p(e.single_pct / 100.0);
        return std::fabs(lr) < std::log1p(margin) ? Within::kYes : Within::kNo;
    }
    return Within::kUnknown;
}

std::string outcome_counts(const std::vector<const AdmittedRun*>& runs) {
    std::map<std::string, std::size_t> n;
    std::size_t rejected = 0;
    for (const auto* r : runs) {
        ++n[r->outcome];
        if (!r->admitted) ++rejected;
    }
    std::string s;
    for (const auto& [k, v] : n) s += (s.empty() ? "" : ", ") + k + " " + std::to_string(v);
    if (rejected > 0) s += "; " + std::to_string(rejected) + " not admitted";
    return s.empty() ? "no runs" : s;
}

std::string outcome_table(const std::vector<const AdmittedRun*>& runs,
                          const std::vector<std::string>& layouts) {
    std::ostringstream s;
    s << "| layout | runs | ok | R (reset) | A (arc) | other | not admitted |\n"
      << "|---|---:|---:|---:|---:|---:|---:|\n";
    for (const auto& l : layouts) {
        std::size_t n = 0, ok = 0, r = 0, a = 0, other = 0, rejected = 0;
        for (const AdmittedRun* run : runs) {
            if (run->layout != l) continue;
            ++n;
            if (!run->admitted) ++rejected;
            if (run->outcome == "ok") {
                ++ok;
            } else if (run->outcome == "R") {
                ++r;
            } else if (run->outcome == "A") {
                ++a;
            } else {
                ++other;
            }
        }
        if (n == 0) continue;
        s << "| " << l << " | " << n << " | " << ok << " | " << r << " | " << a << " | " << other
          << " | " << rejected << " |\n";
    }
    return s.str();
}

std::string tost_row(const std::string& label, CampaignMetric metric, double margin, std::size_t n,
                     const TostResult* t, const std::string& why) {
    std::ostringstream s;
    s << "| " << label << " | " << to_string(metric) << " | " << fmt("%.0f%%", margin * 100)
      << " | ";
    if (t == nullptr) {
        s << n << " | - | - | - | " << why << " | - | - | - | - |\n";
        return s.str();
    }
    s << t->n << " | " << pct(t->mean_effect_pct) << " | [" << pct(t->ci_lo_pct) << ", "
      << pct(t->ci_hi_pct) << "] | " << p_text(t->p) << " | "
      << (t->equivalent ? "equivalent" : "not equivalent") << " | " << pct(t->median_effect_pct)
      << " | [" << pct(t->min_effect_pct) << ", " << pct(t->max_effect_pct) << "] | "
      << fmt("%+.4f m", t->diff_m.mean) << " | [" << fmt("%+.4f", t->diff_m.min) << ", "
      << fmt("%+.4f", t->diff_m.max) << "] m |\n";
    return s.str();
}

std::string tost_rows(const CampaignStats& st, double margin) {
    std::string s;
    for (const auto& c : st.comparisons) {
        s += tost_row(c.layout, c.metric, margin, c.sequences.size(),
                      c.has_result ? &c.tost : nullptr, c.why_not);
    }
    return s;
}

std::string interaction_rows(const std::vector<CampaignInteraction>& ins, const char* what) {
    std::ostringstream s;
    for (const auto& in : ins) {
        s << "| " << what << " | " << to_string(in.metric) << " | ";
        if (!in.has_result) {
            s << "- | - | - | " << in.why_not << " |\n";
            continue;
        }
        const auto& r = in.result;
        s << r.sequences.size() << " | " << fmt("%+.4f m", r.interaction_summary.median) << " | "
          << fmt("%+.4f m", r.interaction_summary.mean) << " | Wilcoxon "
          << to_string(r.wilcoxon.method) << " W=" << fmt("%.1f", r.wilcoxon.statistic)
          << ", p=" << fmt("%.4f", r.wilcoxon.p) << " |\n";
    }
    return s.str();
}

RunRecord record_of(const AdmittedRun& r, const std::string& as_layout) {
    RunRecord rec;
    rec.path = r.id;
    rec.sequence = r.sequence;
    rec.layout = as_layout;
    rec.outcome = r.outcome;
    rec.has_eval = r.has_eval;
    rec.ate_rmse_m = r.ate_rmse_m;
    rec.rmse_z_m = r.rmse_z_m;
    return rec;
}

// Sequence class for the boundary table: the motion in front of the suite's names
// ("vehicle_urban_vlp16_static" -> "vehicle").
std::string sequence_class(const std::string& sequence) {
    return sequence.substr(0, sequence.find('_'));
}

void EffectsCsv::add(const std::string& section, const std::string& label, CampaignMetric metric,
                     const Effect& e) {
    if (e.n == 0) return;
    out << section << "," << label << "," << to_string(metric) << "," << e.n << ",";
    if (e.has_tost) {
        const TostResult& t = e.tost;
        out << fmt("%.4f", t.mean_effect_pct) << "," << fmt("%.4f", t.ci_lo_pct) << ","
            << fmt("%.4f", t.ci_hi_pct) << "," << fmt("%.6g", t.p) << "," << (t.equivalent ? 1 : 0)
            << "\n";
    } else if (e.n == 1) {
        out << fmt("%.4f", e.single_pct) << ",,,,\n";
    } else {
        out << ",,,,\n";
    }
}

}  // namespace plumb::bench::report

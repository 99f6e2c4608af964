// The report's accuracy sections: (a) the nominal factorial and every modifier's cell, (b) the
// correction-regime boundary under periodic LiDAR dropouts, (c) the direction factor, and the
// campaign's declared contrasts.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "plumb/bench/csv.hpp"
#include "report_parts.hpp"

namespace plumb::bench::report {
namespace {

// ---- (a) the nominal factorial and every modifier's cell ----

// The nominal cell: `clean`, else the first modifier known to have no flags; "" when none.
std::string nominal_modifier(const ReportInputs& in) {
    std::string nominal;
    for (const auto& m : in.modifiers) {
        const bool flagless = in.mod(m).known && in.mod(m).args_text.empty();
        if (m == "clean" || (nominal.empty() && flagless)) nominal = m;
    }
    return nominal;
}

// TOST of every layout against the baseline at the 5% and 2% margins, the 2x2 interaction.
void write_layout_tests(const ReportInputs& in, const std::string& mod,
                        const std::vector<RunRecord>& records, EffectsCsv* effects,
                        std::ostream& md) {
    std::ostringstream tables;
    bool any = false;
    for (const double margin : {0.05, 0.02}) {
        CampaignOptions opt;
        opt.baseline_layout = in.baseline;
        opt.tost.margin = margin;
        auto st = campaign_stats(records, opt);
        if (!st) {
            md << "\nNo statistics: " << st.error() << "\n";
            break;
        }
        if (!any) tables << "\n" << kTostHeader;
        any = true;
        tables << tost_rows(*st, margin);
        if (margin != 0.05) continue;
        for (const auto& c : st->comparisons) {
            Effect e;
            e.n = c.sequences.size();
            e.has_tost = c.has_result;
            e.tost = c.tost;
            if (!c.has_result && e.n == 1) continue;  // no value to plot
            effects->add(mod, c.layout + " vs " + in.baseline, c.metric, e);
        }
        if (!st->interactions.empty()) {
            md << "\n2x2 factorial interaction I = FixG+Ba - FixG - FixBa + Online "
                  "(metres, Wilcoxon signed-rank against 0):\n\n"
               << kInteractionHeader << interaction_rows(st->interactions, "layouts g x b_a");
        }
    }
    md << tables.str();
}

// ate_ratios.csv rows: per sequence (medians over repeats), where the baseline has it too.
void write_ratio_rows(const ReportInputs& in, const std::string& mod,
                      const std::vector<const AdmittedRun*>& runs, std::ostream& ratios) {
    std::map<std::string, std::map<std::string, std::vector<const AdmittedRun*>>> v;
    for (const auto* r : runs) {
        if (accuracy_run(*r)) v[r->layout][r->sequence].push_back(r);
    }
    auto med = [](const std::vector<const AdmittedRun*>& x, CampaignMetric m) {
        std::vector<double> y;
        for (const auto* r : x) y.push_back(metric_of(*r, m));
        return summarize(y).median;
    };
    for (const auto& l : in.layouts) {
        if (l == in.baseline) continue;
        for (const auto& [seq, reps] : v[l]) {
            const auto b = v[in.baseline].find(seq);
            if (b == v[in.baseline].end()) continue;
            ratios << mod << "," << l << "," << seq << ","
                   << fmt("%.6f",
                          med(reps, CampaignMetric::kAte) / med(b->second, CampaignMetric::kAte))
                   << ","
                   << fmt("%.6f", med(reps, CampaignMetric::kRmseZ) /
                                      med(b->second, CampaignMetric::kRmseZ))
                   << "\n";
        }
    }
}

void write_modifier_section(const ReportInputs& in, const std::string& mod, bool nominal,
                            EffectsCsv* effects, std::ostream& md, std::ostream& ratios) {
    std::vector<const AdmittedRun*> runs;
    std::vector<RunRecord> records;
    for (const auto& r : in.adm.runs) {
        if (r.modifier != mod) continue;
        runs.push_back(&r);
        if (r.admitted) records.push_back(record_of(r, r.layout));
    }
    const ModifierInfo& info = in.mod(mod);
    const std::string& args = info.args_text;
    if (nominal) {
        md << "\n## Nominal factorial: continuous correction, modifier `" << mod << "`";
    } else {
        md << "\n## Modifier `" << mod << "`";
    }
    md << (!info.known    ? " (flags unknown: no campaign.yaml in the results)"
           : args.empty() ? " (no stream modifier)"
                          : " (`" + args + "`)")
       << "\n\nOutcomes:\n\n"
       << outcome_table(runs, in.layouts);
    if (in.layouts.size() < 2) {
        md << "\nOne layout only: no layout comparison.\n";
        return;
    }
    write_layout_tests(in, mod, records, effects, md);
    write_ratio_rows(in, mod, runs, ratios);
}

// ---- (b) the correction-regime boundary ----

// Gap length -> modifier, over the dropout modifiers without the direction factor and the cell
// they share their other flags with (G = 0), keyed by those other flags.
std::map<std::string, std::map<double, std::string>> dropout_families(const ReportInputs& in) {
    std::map<std::string, std::map<double, std::string>> families;
    for (const auto& m : in.modifiers) {
        const ModifierInfo& mi = in.mod(m);
        if (mi.factor_on || !mi.has_dropout) continue;
        families[mi.rest_no_dropout][mi.gap_s] = m;
    }
    for (auto& [rest, by_gap] : families) {
        for (const auto& m : in.modifiers) {
            const ModifierInfo& mi = in.mod(m);
            if (!mi.factor_on && !mi.has_dropout && mi.rest_no_dropout == rest &&
                by_gap.count(0.0) == 0) {
                by_gap[0.0] = m;
            }
        }
    }
    return families;
}

// One line of "Where equivalence breaks" for a layout and sequence class.
std::string break_line(const std::string& layout, const std::string& baseline,
                       const std::string& cls, bool tested, const std::string& last_inside,
                       const std::string& first_outside, const std::string& failing) {
    std::ostringstream breaks;
    breaks << "- " << layout << " vs " << baseline << ", "
           << (cls.empty() ? "all sequences" : cls + " sequences") << ": ";
    const std::string how = tested ? "equivalent (TOST 5%) on ATE and RMSE_z"
                                   : "within +-5% on ATE and RMSE_z (n=1, no test)";
    const std::string where =
        first_outside == "0" ? "G = 0 s (no dropouts)" : "G = " + first_outside + " s";
    if (first_outside.empty() && last_inside.empty()) {
        breaks << "no gap length with accuracy values in both layouts\n";
    } else if (first_outside.empty()) {
        breaks << how << " at every gap length up to G = " << last_inside << " s\n";
    } else if (last_inside.empty()) {
        breaks << "not " << (tested ? "equivalent (TOST 5%)" : "within +-5% (n=1)") << " on "
               << failing << " already at " << where << "\n";
    } else {
        breaks << how << " up to G = " << last_inside << " s; breaks at " << where << " ("
               << failing << ")\n";
    }
    return breaks.str();
}

// The table rows of one layout and sequence class over the gap lengths; returns its line of
// "Where equivalence breaks".
std::string write_boundary_rows(const ReportInputs& in, const std::string& l,
                                const std::string& cls, const std::map<double, std::string>& by_gap,
                                std::ostream& md) {
    std::string last_inside, first_outside, failing;
    bool tested = false;
    for (const auto& [gap, mod] : by_gap) {
        const auto base = of_class(in.cell(mod, in.baseline), cls);
        const auto treat = of_class(in.cell(mod, l), cls);
        const Effect ate = paired_effect(base, treat, CampaignMetric::kAte, 0.05);
        const Effect rz = paired_effect(base, treat, CampaignMetric::kRmseZ, 0.05);
        const std::string gap_text = fmt("%g", gap);
        md << "| " << l << " | " << (cls.empty() ? "all" : cls) << " | " << gap_text << " | " << mod
           << " | " << std::max(ate.n, rz.n) << " | " << effect_cells(ate) << " | "
           << effect_cells(rz) << " | " << l << ": " << outcome_counts(treat) << "; " << in.baseline
           << ": " << outcome_counts(base) << " |\n";
        const Within wa = within_margin(ate, 0.05);
        const Within wz = within_margin(rz, 0.05);
        if (wa == Within::kUnknown || wz == Within::kUnknown) continue;
        if (!first_outside.empty()) continue;
        tested = tested || ate.has_tost;
        if (wa == Within::kYes && wz == Within::kYes) {
            last_inside = gap_text;
        } else {
            first_outside = gap_text;
            failing = wa == Within::kNo && wz == Within::kNo ? "ATE and RMSE_z"
                      : wa == Within::kNo                    ? "ATE"
                                                             : "RMSE_z";
        }
    }
    return break_line(l, in.baseline, cls, tested, last_inside, first_outside, failing);
}

// ---- declared contrasts ----

// I = (T - B) - (CT - CB) in one layout: the treatment effect beyond the control's.
std::string contrast_interaction_rows(const ReportInputs& in, const StudyContrast& con,
                                      const std::string& l) {
    std::vector<RunRecord> four;
    for (const auto& r : in.adm.runs) {
        if (r.layout != l || !r.admitted) continue;
        const char* as = r.modifier == con.control_baseline    ? "online"
                         : r.modifier == con.control_treatment ? "fix_g"
                         : r.modifier == con.baseline          ? "fix_ba"
                         : r.modifier == con.treatment         ? "fix_g_ba"
                                                               : nullptr;
        if (as != nullptr) four.push_back(record_of(r, as));
    }
    auto st4 = campaign_stats(four, {});
    if (st4 && !st4->interactions.empty()) return interaction_rows(st4->interactions, l.c_str());
    std::ostringstream s;
    s << "| " << l << " | - | - | - | - | " << (st4 ? "a cell has no runs" : st4.error()) << " |\n";
    return s.str();
}

void write_contrast_section(const ReportInputs& in, const StudyContrast& con, EffectsCsv* effects,
                            std::ostream& md) {
    md << "\n### " << con.name << ": `" << con.treatment << "` against `" << con.baseline << "`\n\n"
       << kTostHeader;
    std::ostringstream inter;
    for (const auto& l : in.layouts) {
        std::vector<RunRecord> recs;
        for (const auto& r : in.adm.runs) {
            if (r.layout != l || !r.admitted) continue;
            if (r.modifier == con.baseline || r.modifier == con.treatment) {
                recs.push_back(
                    record_of(r, r.modifier == con.baseline ? "0_baseline" : "1_treatment"));
            }
        }
        CampaignOptions opt;
        opt.baseline_layout = "0_baseline";
        auto st = campaign_stats(recs, opt);
        if (!st) {
            md << tost_row(l, CampaignMetric::kAte, opt.tost.margin, 0, nullptr, st.error());
            continue;
        }
        for (auto& c : st->comparisons) {
            c.layout = l;
            Effect e;
            e.n = c.sequences.size();
            e.has_tost = c.has_result;
            e.tost = c.tost;
            if (c.has_result) effects->add(con.name, l, c.metric, e);
        }
        md << tost_rows(*st, opt.tost.margin);
        if (!con.control_baseline.empty()) inter << contrast_interaction_rows(in, con, l);
    }
    if (!con.control_baseline.empty()) {
        md << "\nInteraction I = (" << con.treatment << " - " << con.baseline << ") - ("
           << con.control_treatment << " - " << con.control_baseline << "), metres:\n\n"
           << kInteractionHeader << inter.str();
    }
}

}  // namespace

void write_modifier_sections(const ReportInputs& in, const std::string& out_dir,
                             EffectsCsv* effects, std::ostream& md) {
    const std::string nominal = nominal_modifier(in);
    if (nominal.empty()) {
        md << "\n## Nominal factorial\n\nNo cell without stream modifiers in this campaign "
              "(no `clean` modifier): no nominal table.\n";
    }
    std::ofstream ratios(out_dir + "/ate_ratios.csv");
    ratios << "modifier,layout,sequence,ate_ratio,rmse_z_ratio\n";
    // The nominal cell first, then the others in campaign order.
    std::vector<std::string> ordered;
    if (!nominal.empty()) ordered.push_back(nominal);
    for (const auto& m : in.modifiers) {
        if (m != nominal) ordered.push_back(m);
    }
    for (const auto& mod : ordered) {
        write_modifier_section(in, mod, mod == nominal, effects, md, ratios);
    }
}

void write_boundary_section(const ReportInputs& in, std::ostream& md) {
    md << "\n## Correction-regime boundary (periodic LiDAR dropouts)\n\n";
    const auto families = dropout_families(in);
    std::vector<std::string> classes = {""};
    std::set<std::string> seen;
    for (const auto& r : in.adm.runs) seen.insert(sequence_class(r.sequence));
    if (seen.size() > 1) classes.insert(classes.end(), seen.begin(), seen.end());
    if (families.empty()) {
        md << "No dropout modifiers (`--dropout G/P`) in this campaign: no boundary table.\n";
    } else if (in.layouts.size() < 2) {
        md << "One layout only: no layout comparison under dropouts.\n";
    }
    std::ostringstream breaks;
    for (const auto& [rest, by_gap] : families) {
        if (in.layouts.size() < 2) break;
        if (!rest.empty()) md << "Other flags: `" << rest << "`\n\n";
        md << "| layout | sequences | G (s) | modifier | n | ATE effect | 90% CI | p | "
              "verdict (5%) | RMSE_z effect | 90% CI | p | verdict (5%) | outcomes |\n"
              "|---|---|---:|---|---:|---:|---|---:|---|---:|---|---:|---|---|\n";
        for (const auto& l : in.layouts) {
            if (l == in.baseline) continue;
            for (const auto& cls : classes) breaks << write_boundary_rows(in, l, cls, by_gap, md);
        }
        md << "\n";
    }
    if (!breaks.str().empty()) md << "Where equivalence breaks:\n\n" << breaks.str();
}

void write_direction_factor_section(const ReportInputs& in, EffectsCsv* effects, std::ostream& md) {
    md << "\n## Direction-factor effects (against the same flags without the factor)\n\n";
    std::vector<std::pair<double, std::string>> with_factor;
    for (const auto& m : in.modifiers) {
        if (in.mod(m).factor_on) with_factor.push_back({to_double(in.mod(m).sigma_deg), m});
    }
    std::sort(with_factor.begin(), with_factor.end(), [](const auto& a, const auto& b) {
        if (std::isnan(a.first) != std::isnan(b.first)) return std::isnan(b.first);
        return a.first < b.first || (a.first == b.first && a.second < b.second);
    });
    if (with_factor.empty()) {
        md << "No modifier enables the direction factor (`--set " << kFactorEnabled
           << "`): no direction-factor table.\n";
        return;
    }
    std::ostringstream missing;
    md << "| sigma (deg) | layout | modifier | reference | n | ATE effect | 90% CI | p | "
          "verdict (5%) | RMSE_z effect | 90% CI | p | verdict (5%) | outcomes |\n"
          "|---:|---|---|---|---:|---:|---|---:|---|---:|---|---:|---|---|\n";
    for (const auto& [sigma, mod] : with_factor) {
        const ModifierInfo& info = in.mod(mod);
        std::string ref;
        for (const auto& m : in.modifiers) {
            if (!in.mod(m).factor_on && in.mod(m).rest_no_factor == info.rest_no_factor) ref = m;
        }
        if (ref.empty()) {
            missing << "- `" << mod << "`: no modifier with the same flags without the "
                    << "factor (`" << info.rest_no_factor << "`)\n";
            continue;
        }
        for (const auto& l : in.layouts) {
            const auto base = in.cell(ref, l);
            const auto treat = in.cell(mod, l);
            const Effect ate = paired_effect(base, treat, CampaignMetric::kAte, 0.05);
            const Effect rz = paired_effect(base, treat, CampaignMetric::kRmseZ, 0.05);
            md << "| " << info.sigma_deg << " | " << l << " | " << mod << " | " << ref << " | "
               << std::max(ate.n, rz.n) << " | " << effect_cells(ate) << " | " << effect_cells(rz)
               << " | factor: " << outcome_counts(treat) << "; reference: " << outcome_counts(base)
               << " |\n";
            const std::string label = "sigma " + info.sigma_deg + " deg / " + l;
            effects->add("direction factor vs none", label, CampaignMetric::kAte, ate);
            effects->add("direction factor vs none", label, CampaignMetric::kRmseZ, rz);
        }
    }
    if (!missing.str().empty()) md << "\nNot compared:\n\n" << missing.str();
}

void write_contrast_sections(const ReportInputs& in, EffectsCsv* effects, std::ostream& md) {
    if (in.campaign.contrasts.empty()) return;
    md << "\n## Contrasts (within each layout)\n";
    for (const auto& con : in.campaign.contrasts) write_contrast_section(in, con, effects, md);
}

}  // namespace plumb::bench::report

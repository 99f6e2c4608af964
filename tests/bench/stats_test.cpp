#include "plumb/bench/stats.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "plumb/bench/json.hpp"
#include "support/bench_cli.hpp"

namespace plumb::bench {
namespace {

namespace fs = std::filesystem;

constexpr double kPi = 3.14159265358979323846;

// Student t CDFs in closed form, independent of Boost: 1 dof (Cauchy) and 3 dof.
double t_cdf_1(double t) { return 0.5 + std::atan(t) / kPi; }
double t_cdf_3(double t) {
    const double u = t / std::sqrt(3.0);
    return 0.5 + (u / (1.0 + u * u) + std::atan(u)) / kPi;
}
double normal_sf(double z) { return 0.5 * std::erfc(z / std::sqrt(2.0)); }

// A directory of this process's own (ctest runs cases as parallel processes), removed after.
class TempDir {
  public:
    TempDir() {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        path_ = fs::temp_directory_path() /
                ("plumb_stats_test_" + std::to_string(::getpid()) + "_" + info->name());
        fs::remove_all(path_);
        fs::create_directories(path_);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path_, ec);
    }
    std::string file(const std::string& name, const std::string& text) const {
        const fs::path p = path_ / name;
        fs::create_directories(p.parent_path());
        std::ofstream(p, std::ios::binary) << text;
        return p.string();
    }
    std::string str() const { return path_.string(); }

  private:
    fs::path path_;
};

std::vector<NamedValue> named(const std::vector<std::pair<std::string, double>>& rows) {
    std::vector<NamedValue> out;
    for (const auto& [s, v] : rows) out.push_back({s, v, 0});
    return out;
}

// ---------------------------------------------------------------- pairing and CSV

TEST(PairBySequence, JoinsByNameInFirstFileOrderAndReportsTheRest) {
    const SampleSet a{"a", named({{"s3", 3.0}, {"s1", 1.0}, {"s2", 2.0}, {"only_a", 9.0}})};
    const SampleSet b{"b", named({{"s1", 10.0}, {"only_b", 8.0}, {"s2", 20.0}, {"s3", 30.0}})};
    auto t = pair_by_sequence({a, b}, ValueRule::kPositiveFinite);
    ASSERT_TRUE(t.ok()) << t.error();
    ASSERT_EQ(t->rows(), 3u);
    EXPECT_EQ(t->sequences, (std::vector<std::string>{"s3", "s1", "s2"}));
    EXPECT_EQ(t->columns[0], (std::vector<double>{3.0, 1.0, 2.0}));
    EXPECT_EQ(t->columns[1], (std::vector<double>{30.0, 10.0, 20.0}));
    ASSERT_EQ(t->unpaired.size(), 2u);
    EXPECT_EQ(t->unpaired[0].sequence, "only_a");
    EXPECT_EQ(t->unpaired[0].missing_from, (std::vector<std::string>{"b"}));
    EXPECT_EQ(t->unpaired[1].sequence, "only_b");
    EXPECT_EQ(t->unpaired[1].missing_from, (std::vector<std::string>{"a"}));
    EXPECT_TRUE(t->excluded.empty());
}

TEST(PairBySequence, NonPositiveAndNonFiniteValuesAreExcludedWithAReason) {
    const double nan = std::nan("");
    const SampleSet a{"base", named({{"x", 1.0}, {"zero", 0.0}, {"neg", 1.0}, {"nan", nan}})};
    const SampleSet b{"treat", named({{"x", 2.0}, {"zero", 1.0}, {"neg", -1.0}, {"nan", 1.0}})};
    auto ratio = pair_by_sequence({a, b}, ValueRule::kPositiveFinite);
    ASSERT_TRUE(ratio.ok());
    EXPECT_EQ(ratio->sequences, (std::vector<std::string>{"x"}));
    ASSERT_EQ(ratio->excluded.size(), 3u);
    EXPECT_EQ(ratio->excluded[0].sequence, "zero");
    EXPECT_EQ(ratio->excluded[0].label, "base");
    EXPECT_EQ(ratio->excluded[0].reason, "not positive");
    EXPECT_EQ(ratio->excluded[1].sequence, "neg");
    EXPECT_EQ(ratio->excluded[1].label, "treat");
    EXPECT_EQ(ratio->excluded[1].value, -1.0);
    EXPECT_EQ(ratio->excluded[2].reason, "non-finite");
    // Differences only need finite values: zero and negative stay.
    auto diff = pair_by_sequence({a, b}, ValueRule::kFinite);
    ASSERT_TRUE(diff.ok());
    EXPECT_EQ(diff->sequences, (std::vector<std::string>{"x", "zero", "neg"}));
    ASSERT_EQ(diff->excluded.size(), 1u);
    EXPECT_EQ(diff->excluded[0].sequence, "nan");
}

TEST(PairBySequence, DuplicateSequenceIsAnError) {
    const SampleSet a{"a", named({{"s1", 1.0}, {"s1", 2.0}})};
    const SampleSet b{"b", named({{"s1", 1.0}})};
    auto t = pair_by_sequence({a, b}, ValueRule::kFinite);
    ASSERT_FALSE(t.ok());
    EXPECT_NE(t.error().find("'s1' appears twice"), std::string::npos) << t.error();
}

TEST(SequenceCsv, ParsesRowsSkippingCommentsBlanksAndCarriageReturns) {
    auto rows = parse_sequence_csv(
        "# ATE per sequence\r\n sequence , value \r\n\r\nurban_a, 1.25\r\ncampus,3e-1\n"
        "hall,nan\n",
        "ate.csv");
    ASSERT_TRUE(rows.ok()) << rows.error();
    ASSERT_EQ(rows->size(), 3u);
    EXPECT_EQ((*rows)[0].sequence, "urban_a");
    EXPECT_EQ((*rows)[0].value, 1.25);
    EXPECT_EQ((*rows)[0].line, 4);
    EXPECT_EQ((*rows)[1].value, 0.3);
    EXPECT_TRUE(std::isnan((*rows)[2].value));
    EXPECT_EQ((*rows)[2].line, 6);
}

TEST(SequenceCsv, MalformedInputNamesFileAndLine) {
    struct Case {
        const char* text;
        const char* expected;
    };
    const Case cases[] = {
        {"", "x.csv: no header line"},
        {"seq,value\na,1\n", "x.csv:1: expected the header 'sequence,value'"},
        {"sequence,value\na,1\nb,1.5m\n", "x.csv:3: value '1.5m' is not a number"},
        {"sequence,value\na,1\nb,\n", "x.csv:3: value '' is not a number"},
        {"sequence,value\na,1,2\n", "x.csv:2: expected 2 fields (sequence,value), got 3"},
        {"sequence,value\n,1\n", "x.csv:2: empty sequence name"},
        {"sequence,value\na,1\n\nb,2\na,3\n", "x.csv:5: sequence 'a' already on line 2"},
    };
    for (const auto& c : cases) {
        auto rows = parse_sequence_csv(c.text, "x.csv");
        ASSERT_FALSE(rows.ok()) << c.text;
        EXPECT_NE(rows.error().find(c.expected), std::string::npos)
            << "got: " << rows.error() << "\nwanted: " << c.expected;
    }
    auto missing = read_sequence_csv("/nonexistent/plumb/ate.csv");
    ASSERT_FALSE(missing.ok());
    EXPECT_NE(missing.error().find("cannot open /nonexistent/plumb/ate.csv"), std::string::npos);
}

TEST(Summary, MeanSdMedianRange) {
    const Summary s = summarize({4.0, 1.0, 3.0, 2.0});
    EXPECT_EQ(s.n, 4u);
    EXPECT_DOUBLE_EQ(s.mean, 2.5);
    EXPECT_DOUBLE_EQ(s.sd, std::sqrt(5.0 / 3.0));
    EXPECT_DOUBLE_EQ(s.median, 2.5);
    EXPECT_EQ(s.min, 1.0);
    EXPECT_EQ(s.max, 4.0);
    EXPECT_DOUBLE_EQ(summarize({5.0, 1.0, 3.0}).median, 3.0);
    EXPECT_TRUE(std::isnan(summarize({1.0}).sd));
}

// ---------------------------------------------------------------- TOST

TEST(Tost, HandCheckedFourPairsAgainstTheClosedFormThreeDofT) {
    // d = ln(B/A) = {0.01, 0.03, -0.01, 0.01}: mean 0.01, sd sqrt(0.0008/3), se sd/2.
    const std::vector<double> a = {2.0, 1.0, 4.0, 0.5};
    std::vector<double> b;
    const double d[] = {0.01, 0.03, -0.01, 0.01};
    for (int i = 0; i < 4; ++i) b.push_back(a[i] * std::exp(d[i]));
    auto r = tost_log_ratio(a, b, {0.05, 0.90});
    ASSERT_TRUE(r.ok()) << r.error();
    const double se = std::sqrt(0.0008 / 3.0) / 2.0;
    const double lo = -std::log(1.05);
    const double up = std::log(1.05);
    EXPECT_EQ(r->n, 4u);
    EXPECT_DOUBLE_EQ(r->dof, 3.0);
    EXPECT_NEAR(r->log_ratio.mean, 0.01, 1e-15);
    EXPECT_NEAR(r->se_log, se, 1e-15);
    EXPECT_NEAR(r->bound_lower_log, lo, 1e-15);
    EXPECT_NEAR(r->bound_upper_log, up, 1e-15);
    EXPECT_NEAR(r->t_lower, (0.01 - lo) / se, 1e-9);
    EXPECT_NEAR(r->t_upper, (0.01 - up) / se, 1e-9);
    const double p_lower = 1.0 - t_cdf_3((0.01 - lo) / se);
    const double p_upper = t_cdf_3((0.01 - up) / se);
    EXPECT_NEAR(r->p_lower / p_lower, 1.0, 1e-9);
    EXPECT_NEAR(r->p_upper / p_upper, 1.0, 1e-9);
    EXPECT_EQ(r->p, std::max(r->p_lower, r->p_upper));
    EXPECT_NEAR(r->p, 0.008848, 1e-6);  // t_upper = -4.7508 on 3 dof
    EXPECT_TRUE(r->equivalent);
    // t_{0.95, 3} = 2.3533634348018264 (tables); CI back-transformed.
    const double hw = 2.3533634348018264 * se;
    EXPECT_NEAR(r->ci_lo_pct, 100.0 * std::expm1(0.01 - hw), 1e-9);
    EXPECT_NEAR(r->ci_hi_pct, 100.0 * std::expm1(0.01 + hw), 1e-9);
    EXPECT_NEAR(r->mean_effect_pct, 100.0 * std::expm1(0.01), 1e-12);
    EXPECT_NEAR(r->median_effect_pct, 100.0 * std::expm1(0.01), 1e-12);
    EXPECT_NEAR(r->min_effect_pct, 100.0 * std::expm1(-0.01), 1e-12);
    EXPECT_NEAR(r->max_effect_pct, 100.0 * std::expm1(0.03), 1e-12);
    // Absolute differences B - A in the data's unit.
    EXPECT_NEAR(r->diff_m.min, 4.0 * std::expm1(-0.01), 1e-12);
    EXPECT_NEAR(r->diff_m.max, 1.0 * std::expm1(0.03), 1e-12);
    EXPECT_NEAR(r->diff_m.median, 0.5 * (0.5 * std::expm1(0.01) + 2.0 * std::expm1(0.01)), 1e-12);
}

TEST(Tost, TwoPairsUseTheCauchyAndALargeEffectIsNotEquivalent) {
    // d = {0.10, 0.14}: mean 0.12 (+12.7%), sd 0.02 sqrt(2), se 0.02, 1 dof.
    const std::vector<double> a = {1.0, 1.0};
    const std::vector<double> b = {std::exp(0.10), std::exp(0.14)};
    auto r = tost_log_ratio(a, b, {0.05, 0.90});
    ASSERT_TRUE(r.ok());
    const double se = 0.02;
    EXPECT_NEAR(r->p_lower, 1.0 - t_cdf_1((0.12 + std::log(1.05)) / se), 1e-12);
    EXPECT_NEAR(r->p_upper, t_cdf_1((0.12 - std::log(1.05)) / se), 1e-12);
    EXPECT_GT(r->p_upper, 0.9);
    EXPECT_FALSE(r->equivalent);
    const double hw = std::tan(kPi * 0.45) * se;  // t_{0.95, 1}
    EXPECT_NEAR(r->ci_lo_pct, 100.0 * std::expm1(0.12 - hw), 1e-9);
    EXPECT_NEAR(r->ci_hi_pct, 100.0 * std::expm1(0.12 + hw), 1e-9);
}

TEST(Tost, CiUsesTheClosedFormQuantileAtFourDof) {
    // For 4 dof, F^-1(p) = 2 sqrt(q - 1) with q = cos(acos(sqrt(a)) / 3) / sqrt(a), a = 4p(1-p).
    const std::vector<double> a = {1.0, 1.0, 1.0, 1.0, 1.0};
    const std::vector<double> b = {std::exp(0.02), std::exp(-0.01), std::exp(0.0), std::exp(0.04),
                                   std::exp(0.01)};
    auto r = tost_log_ratio(a, b);
    ASSERT_TRUE(r.ok());
    const double al = 4.0 * 0.95 * 0.05;
    const double q = std::cos(std::acos(std::sqrt(al)) / 3.0) / std::sqrt(al);
    const double t95 = 2.0 * std::sqrt(q - 1.0);  // 2.1318467863266503
    EXPECT_NEAR(std::log1p(r->ci_hi_pct / 100.0) - r->log_ratio.mean, t95 * r->se_log, 1e-15);
    EXPECT_NEAR(r->log_ratio.mean - std::log1p(r->ci_lo_pct / 100.0), t95 * r->se_log, 1e-15);
}

TEST(Tost, WiderMarginGivesSmallerP) {
    const std::vector<double> a = {1.0, 2.0, 3.0, 4.0, 5.0};
    const std::vector<double> b = {1.01, 2.05, 2.97, 4.08, 5.02};
    auto narrow = tost_log_ratio(a, b, {0.02, 0.90});
    auto wide = tost_log_ratio(a, b, {0.05, 0.90});
    ASSERT_TRUE(narrow.ok() && wide.ok());
    EXPECT_LT(wide->p, narrow->p);
    EXPECT_EQ(wide->ci_lo_pct, narrow->ci_lo_pct);  // the CI does not depend on the margin
}

TEST(Tost, IdenticalRatiosDecideWithoutSpread) {
    auto inside = tost_log_ratio({1.0, 2.0, 4.0}, {1.01, 2.02, 4.04});
    ASSERT_TRUE(inside.ok());
    EXPECT_EQ(inside->p, 0.0);
    EXPECT_TRUE(inside->equivalent);
    EXPECT_NEAR(inside->ci_lo_pct, 1.0, 1e-9);
    EXPECT_NEAR(inside->ci_hi_pct, 1.0, 1e-9);
    auto outside = tost_log_ratio({1.0, 2.0}, {1.1, 2.2});
    ASSERT_TRUE(outside.ok());
    EXPECT_EQ(outside->p, 1.0);
    EXPECT_FALSE(outside->equivalent);
}

TEST(Tost, BadInputIsAnError) {
    EXPECT_NE(tost_log_ratio({1.0}, {1.0}).error().find("at least 2 pairs, got 1"),
              std::string::npos);
    EXPECT_NE(tost_log_ratio({1.0, 2.0}, {1.0}).error().find("paired"), std::string::npos);
    EXPECT_NE(tost_log_ratio({1.0, 0.0}, {1.0, 1.0}).error().find("positive finite"),
              std::string::npos);
    EXPECT_NE(tost_log_ratio({1.0, 2.0}, {1.0, 2.0}, {0.0, 0.9}).error().find("margin"),
              std::string::npos);
    EXPECT_NE(tost_log_ratio({1.0, 2.0}, {1.0, 2.0}, {0.05, 1.0}).error().find("CI level"),
              std::string::npos);
}

// ---------------------------------------------------------------- Wilcoxon

TEST(Wilcoxon, ExactFiveUntied) {
    // Ranks 1..5, W+ = 12, W- = 3; subsets of {1..5} with sum <= 3: {}, 1, 2, 3, 1+2 -> 5/32.
    auto r = wilcoxon_signed_rank({1.0, 2.0, -3.0, 4.0, 5.0});
    ASSERT_TRUE(r.ok()) << r.error();
    EXPECT_EQ(r->method, WilcoxonMethod::kExact);
    EXPECT_EQ(r->w_plus, 12.0);
    EXPECT_EQ(r->w_minus, 3.0);
    EXPECT_EQ(r->statistic, 3.0);
    EXPECT_FALSE(r->ties);
    EXPECT_DOUBLE_EQ(r->p, 10.0 / 32.0);
    // All of one sign: the smallest two-sided p for n = 5 is 2/32.
    EXPECT_DOUBLE_EQ(wilcoxon_signed_rank({1.0, 2.0, 3.0, 4.0, 5.0})->p, 2.0 / 32.0);
    // Symmetric: negating every difference changes nothing.
    EXPECT_DOUBLE_EQ(wilcoxon_signed_rank({-1.0, -2.0, 3.0, -4.0, -5.0})->p, 10.0 / 32.0);
}

TEST(Wilcoxon, ZerosAreDroppedAsScipysWilcoxMethod) {
    auto r = wilcoxon_signed_rank({0.0, 1.0, 0.0, 2.0, -3.0, 4.0, 5.0});
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r->n_total, 7u);
    EXPECT_EQ(r->n_zero, 2u);
    EXPECT_EQ(r->n, 5u);
    EXPECT_DOUBLE_EQ(r->p, 10.0 / 32.0);
}

TEST(Wilcoxon, ExactWithTiesUsesTheObservedMidranks) {
    // |d| = 1, 1, 2, 2 -> midranks 1.5, 1.5, 3.5, 3.5; W+ = 8.5. Sign patterns with W+ <= 1.5:
    // none or one of the 1.5s -> 3 of 16, so p = 2 * 3/16.
    auto r = wilcoxon_signed_rank({1.0, -1.0, 2.0, 2.0});
    ASSERT_TRUE(r.ok());
    EXPECT_TRUE(r->ties);
    EXPECT_EQ(r->tie_groups, 2u);
    EXPECT_EQ(r->w_plus, 8.5);
    EXPECT_EQ(r->w_minus, 1.5);
    EXPECT_EQ(r->method, WilcoxonMethod::kExact);
    EXPECT_DOUBLE_EQ(r->p, 0.375);
}

TEST(Wilcoxon, NormalApproximationByHand) {
    // Forced normal on {1, 2, -3, 4, 5}: mean 7.5, variance 5*6*11/24, T = 3, continuity +0.5.
    WilcoxonOptions o;
    o.exact_max_n = 0;
    auto r = wilcoxon_signed_rank({1.0, 2.0, -3.0, 4.0, 5.0}, o);
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r->method, WilcoxonMethod::kNormal);
    const double z = (3.0 - 7.5 + 0.5) / std::sqrt(13.75);
    EXPECT_NEAR(r->z, z, 1e-14);
    EXPECT_NEAR(r->p, 2.0 * normal_sf(std::fabs(z)), 1e-14);
    o.continuity_correction = false;
    const double z_raw = (3.0 - 7.5) / std::sqrt(13.75);
    EXPECT_NEAR(wilcoxon_signed_rank({1.0, 2.0, -3.0, 4.0, 5.0}, o)->p,
                2.0 * normal_sf(std::fabs(z_raw)), 1e-14);
    // Ties shrink the variance: {1, 1, -2, 3}: ranks 1.5 1.5 3 4, one pair -> 2*3 = 6 / 2.
    o.continuity_correction = true;
    auto tied = wilcoxon_signed_rank({1.0, 1.0, -2.0, 3.0}, o);
    ASSERT_TRUE(tied.ok());
    const double sd = std::sqrt((4.0 * 5.0 * 9.0 - 0.5 * 6.0) / 24.0);
    EXPECT_NEAR(tied->z, (3.0 - 5.0 + 0.5) / sd, 1e-14);
}

TEST(Wilcoxon, BadInputIsAnError) {
    EXPECT_NE(wilcoxon_signed_rank({0.0, 0.0}).error().find("all 2 differences are zero"),
              std::string::npos);
    EXPECT_NE(wilcoxon_signed_rank({}).error().find("no differences"), std::string::npos);
    EXPECT_NE(wilcoxon_signed_rank({1.0, std::nan("")}).error().find("not finite"),
              std::string::npos);
    WilcoxonOptions o;
    o.exact_max_n = kWilcoxonExactLimit + 1;
    EXPECT_FALSE(wilcoxon_signed_rank({1.0, 2.0}, o).ok());
}

TEST(Wilcoxon, ExactMatchesFullEnumerationAtTheLimitOfTheDefault) {
    // 2^16 sign patterns enumerated directly, with ties, against the dynamic programme.
    const std::vector<double> d = {0.3, -0.1, 0.2,  0.2, -0.4, 0.5,  0.1, -0.6,
                                   0.7, 0.3,  -0.2, 0.8, 0.9,  -0.3, 1.0, 1.1};
    auto r = wilcoxon_signed_rank(d);
    ASSERT_TRUE(r.ok());
    ASSERT_EQ(r->method, WilcoxonMethod::kExact);
    // Midranks by brute force.
    std::vector<double> rank(d.size());
    for (std::size_t i = 0; i < d.size(); ++i) {
        double less = 0, equal = 0;
        for (double v : d) {
            less += std::fabs(v) < std::fabs(d[i]);
            equal += std::fabs(v) == std::fabs(d[i]);
        }
        rank[i] = less + (equal + 1.0) / 2.0;
    }
    std::uint64_t below = 0, above = 0;
    const std::uint32_t patterns = 1u << d.size();
    for (std::uint32_t mask = 0; mask < patterns; ++mask) {
        double w = 0;
        for (std::size_t i = 0; i < d.size(); ++i) {
            if (mask & (1u << i)) w += rank[i];
        }
        below += w <= r->w_plus;
        above += w >= r->w_plus;
    }
    const double p = std::min(1.0, 2.0 * static_cast<double>(std::min(below, above)) / patterns);
    EXPECT_DOUBLE_EQ(r->p, p);
}

// ---------------------------------------------------------------- interaction

TEST(Interaction, PerSequenceContrastAndItsTest) {
    // I = GB - G - B + O = 0.5 on every sequence: three tied positive ranks, exact p = 2/8.
    auto r = factorial_interaction({"s1", "s2", "s3"}, {1.0, 2.0, 3.0}, {1.5, 2.0, 3.0},
                                   {1.0, 2.5, 3.0}, {2.0, 3.0, 3.5});
    ASSERT_TRUE(r.ok()) << r.error();
    ASSERT_EQ(r->interaction.size(), 3u);
    for (double i : r->interaction) EXPECT_NEAR(i, 0.5, 1e-15);
    EXPECT_NEAR(r->delta_g.mean, 0.5 / 3.0, 1e-15);
    EXPECT_NEAR(r->delta_ba.mean, 0.5 / 3.0, 1e-15);
    EXPECT_NEAR(r->delta_gba.mean, 2.5 / 3.0, 1e-15);
    EXPECT_EQ(r->wilcoxon.w_plus, 6.0);
    EXPECT_TRUE(r->wilcoxon.ties);
    EXPECT_DOUBLE_EQ(r->wilcoxon.p, 0.25);
    // Additive effects have no interaction: the test is undefined and says so.
    auto additive =
        factorial_interaction({"s1", "s2"}, {1.0, 2.0}, {2.0, 3.0}, {1.5, 2.5}, {2.5, 3.5});
    ASSERT_FALSE(additive.ok());
    EXPECT_NE(additive.error().find("zero"), std::string::npos);
    EXPECT_FALSE(factorial_interaction({"s1"}, {1.0}, {1.0}, {1.0}, {2.0}).ok());
}

// ---------------------------------------------------------------- scipy verification

// Deterministic inputs: raw mt19937_64 words (fixed by the standard), not std distributions
// (whose algorithms are implementation-defined).
class Draws {
  public:
    explicit Draws(std::uint64_t seed) : rng_(seed) {}
    double uniform() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }
    double normal() {
        const double u1 = 1.0 - uniform();
        return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * uniform());
    }

  private:
    std::mt19937_64 rng_;
};

struct TostCase {
    std::string name;
    std::vector<double> a, b;
    double margin;
};
struct WilcoxonCase {
    std::string name;
    std::string kind;  // wilcoxon_exact | wilcoxon_perm | wilcoxon_approx
    std::vector<double> d;
    bool correction = true;
};

TostCase make_tost(const std::string& name, std::size_t n, double shift, double spread,
                   double margin, std::uint64_t seed) {
    Draws draws(seed);
    TostCase c{name, {}, {}, margin};
    for (std::size_t i = 0; i < n; ++i) {
        const double a = std::exp(0.5 * draws.normal());  // metres, spread over sequences
        c.a.push_back(a);
        c.b.push_back(a * std::exp(shift + spread * draws.normal()));
    }
    return c;
}

// Differences, rounded to `step` when step > 0 (ties and zeros), exact zeros added.
std::vector<double> make_d(std::size_t n, double shift, double step, std::size_t zeros,
                           std::uint64_t seed) {
    Draws draws(seed);
    std::vector<double> d;
    for (std::size_t i = 0; i < n; ++i) {
        double v = shift + draws.normal();
        if (step > 0) v = std::round(v / step) * step;
        if (v == 0.0) v = step;  // keep the zero count exact
        d.push_back(v);
    }
    for (std::size_t i = 0; i < zeros; ++i) d.insert(d.begin() + static_cast<long>(3 * i), 0.0);
    return d;
}

std::string scipy_cases_json(const std::vector<TostCase>& tc, const std::vector<WilcoxonCase>& wc) {
    JsonWriter w;
    w.begin_array();
    for (const auto& c : tc) {
        w.begin_object().field("name", c.name).field("kind", "tost").field("margin", c.margin);
        w.key("a").begin_array();
        for (double v : c.a) w.value(v);
        w.end_array().key("b").begin_array();
        for (double v : c.b) w.value(v);
        w.end_array().end_object();
    }
    for (const auto& c : wc) {
        w.begin_object().field("name", c.name).field("kind", c.kind);
        w.field("correction", c.correction).key("d").begin_array();
        for (double v : c.d) w.value(v);
        w.end_array().end_object();
    }
    w.end_array();
    return w.str();
}

// Largest relative deviation seen per tolerance, printed so a run shows how close the agreement
// is.
std::map<double, double> g_worst_rel_by_tolerance;

void expect_rel(double actual, double expected, double rel, const std::string& what) {
    const double dev = std::fabs(actual - expected) / std::max(std::fabs(expected), 1e-300);
    double& worst = g_worst_rel_by_tolerance[rel];
    worst = std::max(worst, dev);
    EXPECT_LE(std::fabs(actual - expected), rel * std::fabs(expected))
        << what << ": plumb " << actual << " scipy " << expected;
}

TEST(StatsScipy, TostAndWilcoxonAgreeWithScipy) {
    const std::string python = PLUMB_PYTHON;
    const std::string script = std::string(PLUMB_SOURCE_DIR) + "/tests/bench/stats_scipy_check.py";
    if (!fs::exists(python)) GTEST_SKIP() << python << " is absent: no scipy reference";
    ASSERT_TRUE(fs::exists(script)) << script;

    const std::vector<TostCase> tost_cases = {
        make_tost("tost_study_like_n12", 12, 0.001, 0.02, 0.05, 11),
        make_tost("tost_margin2_n12", 12, 0.001, 0.02, 0.02, 11),
        make_tost("tost_effect_n5", 5, 0.08, 0.05, 0.05, 12),
        make_tost("tost_tight_n30", 30, -0.004, 0.01, 0.05, 13),
        make_tost("tost_n2", 2, 0.01, 0.03, 0.05, 14),
        make_tost("tost_far_n8", 8, 0.6, 0.05, 0.05, 15),  // p_upper near 1, p_lower tiny
    };
    std::vector<WilcoxonCase> w_cases = {
        {"exact_n8", "wilcoxon_exact", make_d(8, 0.5, 0.0, 0, 21)},
        {"exact_n15", "wilcoxon_exact", make_d(15, 0.3, 0.0, 0, 22)},
        {"exact_n25", "wilcoxon_exact", make_d(25, 0.6, 0.0, 0, 23)},
        {"exact_n20_all_positive", "wilcoxon_exact", {}},
        {"perm_ties_n12", "wilcoxon_perm", make_d(12, 0.4, 0.5, 0, 24)},
        {"perm_ties_zeros_n14", "wilcoxon_perm", make_d(11, 0.6, 0.5, 3, 25)},
        {"approx_n40", "wilcoxon_approx", make_d(40, 0.3, 0.0, 0, 26)},
        {"approx_ties_zeros_n60", "wilcoxon_approx", make_d(57, 0.2, 0.25, 3, 27)},
        {"approx_no_correction_n50", "wilcoxon_approx", make_d(50, -0.35, 0.0, 0, 28), false},
        {"approx_heavy_ties_n80", "wilcoxon_approx", make_d(80, 0.1, 1.0, 4, 29)},
    };
    for (int i = 1; i <= 20; ++i) w_cases[3].d.push_back(0.1 * i);

    const TempDir dir;
    const std::string in = dir.file("cases.json", scipy_cases_json(tost_cases, w_cases));
    const std::string out = dir.str() + "/scipy.json";
    const std::string err = dir.str() + "/scipy.err";
    const int status =
        std::system((python + " " + script + " " + in + " " + out + " 2> " + err).c_str());
    std::ifstream err_file(err);
    const std::string err_text((std::istreambuf_iterator<char>(err_file)), {});
    if (WIFEXITED(status) && WEXITSTATUS(status) == 77) {
        GTEST_SKIP() << "scipy is not importable by " << python << ": " << err_text;
    }
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << err_text;
    std::ifstream out_file(out);
    const std::string out_text((std::istreambuf_iterator<char>(out_file)), {});
    auto json = parse_json(out_text);
    ASSERT_TRUE(json.ok()) << json.error();
    const JsonValue* results = json->find("results");
    ASSERT_NE(results, nullptr);
    const auto ref = [&](const std::string& name, const char* field) {
        const JsonValue* c = results->find(name);
        const JsonValue* v = c != nullptr ? c->find(field) : nullptr;
        EXPECT_TRUE(v != nullptr && v->is_number()) << name << "." << field;
        return v != nullptr ? v->number : std::nan("");
    };

    constexpr double kExactRel = 1e-9;
    constexpr double kApproxRel = 1e-6;
    for (const auto& c : tost_cases) {
        auto r = tost_log_ratio(c.a, c.b, {c.margin, 0.90});
        ASSERT_TRUE(r.ok()) << c.name << ": " << r.error();
        expect_rel(r->p_lower, ref(c.name, "p_lower"), kExactRel, c.name + " p_lower");
        expect_rel(r->p_upper, ref(c.name, "p_upper"), kExactRel, c.name + " p_upper");
        expect_rel(r->t_lower, ref(c.name, "t_lower"), kExactRel, c.name + " t_lower");
        expect_rel(r->t_upper, ref(c.name, "t_upper"), kExactRel, c.name + " t_upper");
        // scipy 1.10's t.ppf (cephes stdtrit) is good to a few 1e-9 at low dof (2.3e-9 at 4 dof
        // against a 40-digit mpmath root); Boost's quantile is checked against closed forms in
        // Tost.CiUsesTheClosedFormQuantileAtFourDof.
        constexpr double kScipyQuantileRel = 1e-8;
        expect_rel(r->ci_lo_pct, 100.0 * std::expm1(ref(c.name, "ci_lo_log")), kScipyQuantileRel,
                   c.name + " ci_lo");
        expect_rel(r->ci_hi_pct, 100.0 * std::expm1(ref(c.name, "ci_hi_log")), kScipyQuantileRel,
                   c.name + " ci_hi");
    }
    for (const auto& c : w_cases) {
        WilcoxonOptions o;
        o.continuity_correction = c.correction;
        auto r = wilcoxon_signed_rank(c.d, o);
        ASSERT_TRUE(r.ok()) << c.name << ": " << r.error();
        if (c.kind == "wilcoxon_approx") {
            ASSERT_EQ(r->method, WilcoxonMethod::kNormal) << c.name;
            expect_rel(r->statistic, ref(c.name, "statistic"), 1e-15, c.name + " statistic");
            expect_rel(r->z, ref(c.name, "z"), kApproxRel, c.name + " z");
            expect_rel(r->p, ref(c.name, "p"), kApproxRel, c.name + " p");
        } else {
            ASSERT_EQ(r->method, WilcoxonMethod::kExact) << c.name;
            if (c.kind == "wilcoxon_exact") {
                EXPECT_FALSE(r->ties) << c.name;
                expect_rel(r->statistic, ref(c.name, "statistic"), 1e-15, c.name + " statistic");
            } else {
                EXPECT_TRUE(r->ties) << c.name;
                expect_rel(r->w_plus, ref(c.name, "w_plus"), 1e-15, c.name + " w_plus");
            }
            expect_rel(r->p, ref(c.name, "p"), kExactRel, c.name + " p");
        }
    }
    std::printf("scipy %s, worst relative deviation by tolerance:\n",
                json->find("scipy_version")->string.c_str());
    for (const auto& [tol, worst] : g_worst_rel_by_tolerance) {
        std::printf("  tolerance %.0e: worst %.2e\n", tol, worst);
    }
    // The cases cover what they claim to.
    EXPECT_GT(wilcoxon_signed_rank(w_cases[5].d)->n_zero, 0u);
    EXPECT_TRUE(wilcoxon_signed_rank(w_cases[7].d)->ties);
    EXPECT_GT(wilcoxon_signed_rank(w_cases[7].d)->n_zero, 0u);
}

// ---------------------------------------------------------------- campaign directory

std::string manifest(const std::string& input, const std::string& layout,
                     const std::string& outcome, double ate, double rmse_z, bool eval = true) {
    JsonWriter w(2);
    w.begin_object().field("tool", "plumb replay").field("input", input);
    w.field("layout", layout).field("outcome", outcome);
    if (eval) {
        w.key("eval").begin_object().field("ate_rmse_m", ate).field("rmse_z_m", rmse_z);
        w.end_object();
    }
    w.end_object();
    return w.str();
}

TEST(CampaignStats, GroupsBySequenceAndLayoutCountsResetsAndMatchesDirectTost) {
    const TempDir dir;
    const std::vector<std::string> seqs = {"urban_a", "urban_b", "hall", "campus"};
    const std::vector<double> online_ate = {1.0, 2.0, 0.5, 4.0};
    const std::vector<double> fixg_ate = {1.02, 1.96, 0.51, 4.1};
    const std::vector<double> online_z = {0.2, 0.4, 0.1, 0.8};
    const std::vector<double> fixg_z = {0.21, 0.39, 0.1, 0.82};
    for (std::size_t i = 0; i < seqs.size(); ++i) {
        dir.file("online/" + seqs[i] + "/manifest.json",
                 manifest("/bags/" + seqs[i] + ".bag", "online", "ok", online_ate[i], online_z[i]));
        // A path-length anomaly ("A") keeps its metrics in the pairs and is counted.
        dir.file("fix_g/" + seqs[i] + "/manifest.json",
                 manifest("/bags/" + seqs[i] + ".bag", "fix_g", i == 2 ? "A" : "ok", fixg_ate[i],
                          fixg_z[i]));
    }
    // A repeat of one online cell: the median of 1.0 and 3.0 (2.0) replaces it.
    dir.file("online/urban_a_r2/manifest.json",
             manifest("/bags/urban_a.bag", "online", "ok", 3.0, 0.2));
    // fix_ba: one reset, one not initialised, one without eval, one ok -> no TOST.
    dir.file("fix_ba/urban_a/manifest.json", manifest("/b/urban_a.bag", "fix_ba", "R", 9, 9));
    dir.file("fix_ba/urban_b/manifest.json",
             manifest("/b/urban_b.bag", "fix_ba", "not_initialized", 0, 0, false));
    dir.file("fix_ba/hall/manifest.json", manifest("/b/hall.bag", "fix_ba", "ok", 0, 0, false));
    dir.file("fix_ba/campus/manifest.json", manifest("/b/campus.bag", "fix_ba", "ok", 4.0, 0.8));
    dir.file("broken/manifest.json", "{\"layout\": \"online\"");
    dir.file("nolayout/manifest.json", "{\"outcome\": \"ok\", \"input\": \"x.bag\"}");
    dir.file("online/notes.txt", "not a manifest");

    auto scanned = scan_campaign(dir.str());
    ASSERT_TRUE(scanned.ok()) << scanned.error();
    EXPECT_EQ(scanned->runs.size(), 13u);
    ASSERT_EQ(scanned->unreadable.size(), 2u);
    EXPECT_NE(scanned->unreadable[0].path.find("broken"), std::string::npos);
    EXPECT_NE(scanned->unreadable[1].reason.find("layout"), std::string::npos);

    auto stats = campaign_stats(scanned->runs);
    ASSERT_TRUE(stats.ok()) << stats.error();
    EXPECT_EQ(stats->repeated_cells, 1u);
    const LayoutCounts& ba = stats->counts.at("fix_ba");
    EXPECT_EQ(ba.runs, 4u);
    EXPECT_EQ(ba.resets, 1u);
    EXPECT_EQ(ba.accuracy_runs, 1u);
    EXPECT_EQ(ba.other.at("not_initialized"), 1u);
    EXPECT_EQ(ba.other.at("no_eval"), 1u);
    EXPECT_EQ(stats->counts.at("online").runs, 5u);
    EXPECT_EQ(stats->counts.at("fix_g").arc_flagged, 1u);
    EXPECT_EQ(stats->counts.at("fix_g").accuracy_runs, 4u);
    EXPECT_EQ(ba.arc_flagged, 0u);

    // fix_ba then fix_g (name order), ATE then RMSE_z.
    ASSERT_EQ(stats->comparisons.size(), 4u);
    const CampaignComparison& ba_ate = stats->comparisons[0];
    EXPECT_EQ(ba_ate.layout, "fix_ba");
    EXPECT_FALSE(ba_ate.has_result);
    EXPECT_EQ(ba_ate.sequences, (std::vector<std::string>{"campus"}));
    EXPECT_EQ(ba_ate.unpaired.size(), 3u);
    EXPECT_NE(ba_ate.why_not.find("1 paired sequence"), std::string::npos);

    const CampaignComparison& g_ate = stats->comparisons[2];
    ASSERT_EQ(g_ate.layout, "fix_g");
    ASSERT_EQ(g_ate.metric, CampaignMetric::kAte);
    ASSERT_TRUE(g_ate.has_result) << g_ate.why_not;
    // Sequences in name order; urban_a's online value is the median of its repeats.
    EXPECT_EQ(g_ate.sequences, (std::vector<std::string>{"campus", "hall", "urban_a", "urban_b"}));
    auto direct = tost_log_ratio({4.0, 0.5, 2.0, 2.0}, {4.1, 0.51, 1.02, 1.96});
    ASSERT_TRUE(direct.ok());
    EXPECT_DOUBLE_EQ(g_ate.tost.p, direct->p);
    EXPECT_DOUBLE_EQ(g_ate.tost.mean_effect_pct, direct->mean_effect_pct);
    const CampaignComparison& g_z = stats->comparisons[3];
    ASSERT_TRUE(g_z.has_result);
    auto direct_z = tost_log_ratio({0.8, 0.1, 0.2, 0.4}, {0.82, 0.1, 0.21, 0.39});
    EXPECT_DOUBLE_EQ(g_z.tost.ci_hi_pct, direct_z->ci_hi_pct);

    CampaignOptions other;
    other.baseline_layout = "fix_g_ba";
    auto missing = campaign_stats(scanned->runs, other);
    ASSERT_FALSE(missing.ok());
    EXPECT_NE(missing.error().find("layouts found: fix_ba, fix_g, online"), std::string::npos)
        << missing.error();
    EXPECT_FALSE(scan_campaign(dir.str() + "/absent").ok());
}

TEST(CampaignStats, FactorialInteractionWhenAllFourLayoutsRan) {
    std::vector<RunRecord> runs;
    const auto add = [&](const std::string& seq, const std::string& layout, double ate,
                         const std::string& outcome = "ok") {
        runs.push_back({"m", seq, layout, outcome, true, ate, ate / 10.0});
    };
    // I = GB - G - B + O: s1 +0.5, s2 +1.0, s3 -0.25, s4 reset in fix_g_ba (not paired).
    add("s1", "online", 1.0), add("s1", "fix_g", 1.5), add("s1", "fix_ba", 1.0);
    add("s1", "fix_g_ba", 2.0);
    add("s2", "online", 2.0), add("s2", "fix_g", 2.0), add("s2", "fix_ba", 2.5);
    add("s2", "fix_g_ba", 3.5);
    add("s3", "online", 3.0), add("s3", "fix_g", 3.25), add("s3", "fix_ba", 3.0);
    add("s3", "fix_g_ba", 3.0);
    add("s4", "online", 1.0), add("s4", "fix_g", 1.0), add("s4", "fix_ba", 1.0);
    add("s4", "fix_g_ba", 0.0, "R");
    auto stats = campaign_stats(runs);
    ASSERT_TRUE(stats.ok()) << stats.error();
    ASSERT_EQ(stats->interactions.size(), 2u);
    const CampaignInteraction& ate = stats->interactions[0];
    ASSERT_EQ(ate.metric, CampaignMetric::kAte);
    ASSERT_TRUE(ate.has_result) << ate.why_not;
    EXPECT_EQ(ate.result.sequences, (std::vector<std::string>{"s1", "s2", "s3"}));
    EXPECT_EQ(ate.result.interaction, (std::vector<double>{0.5, 1.0, -0.25}));
    ASSERT_EQ(ate.unpaired.size(), 1u);
    EXPECT_EQ(ate.unpaired[0].sequence, "s4");
    EXPECT_EQ(ate.unpaired[0].missing_from, (std::vector<std::string>{"fix_g_ba"}));
    // Ranks 2, 3, 1 with signs +, +, -: W+ = 5, W- = 1; P(W+ <= 1) = 2/8 -> p = 0.5.
    EXPECT_EQ(ate.result.wilcoxon.w_plus, 5.0);
    EXPECT_DOUBLE_EQ(ate.result.wilcoxon.p, 0.5);
    ASSERT_TRUE(stats->interactions[1].has_result);
    EXPECT_NEAR(stats->interactions[1].result.interaction[1], 0.1, 1e-15);

    runs.erase(std::remove_if(runs.begin(), runs.end(),
                              [](const RunRecord& r) { return r.layout == "fix_ba"; }),
               runs.end());
    EXPECT_TRUE(campaign_stats(runs)->interactions.empty());
}

TEST(CampaignStats, ManifestSequenceFieldWinsAndNullMetricsAreReported) {
    auto run = parse_run_manifest(
        R"({"sequence": "s1", "input": "/x/other.bag", "layout": "online", "outcome": "ok",
            "eval": {"ate_rmse_m": null, "rmse_z_m": 0.5}})",
        "m.json");
    ASSERT_TRUE(run.ok()) << run.error();
    EXPECT_EQ(run->sequence, "s1");
    EXPECT_TRUE(run->has_eval);
    EXPECT_TRUE(std::isnan(run->ate_rmse_m));
    RunRecord b = *run;
    b.layout = "fix_g";
    b.ate_rmse_m = 1.0;
    auto stats = campaign_stats({*run, b});
    ASSERT_TRUE(stats.ok());
    ASSERT_EQ(stats->comparisons[0].excluded.size(), 1u);
    EXPECT_EQ(stats->comparisons[0].excluded[0].reason, "non-finite");
    EXPECT_EQ(stats->comparisons[0].excluded[0].label, "online");
    EXPECT_FALSE(parse_run_manifest(R"({"layout": "online", "outcome": "ok"})", "m").ok());
    EXPECT_FALSE(parse_run_manifest(R"({"layout": "online", "outcome": "ok", "input": "a",
                                        "eval": {"rmse_z_m": 1}})",
                                    "m")
                     .ok());
}

// ---------------------------------------------------------------- command line

struct CommandResult {
    int code;
    std::string out;
    std::string err;
};

CommandResult run_stats(std::vector<std::string> args) {
    args.insert(args.begin(), "stats");
    test::CliRun run = test::run_plumb(args);
    return CommandResult{run.rc, std::move(run.out), std::move(run.err)};
}

TEST(CmdStats, TostJsonCarriesTheContractFields) {
    const TempDir dir;
    const std::string a =
        dir.file("a.csv", "sequence,value\ns1,1.0\ns2,2.0\ns3,0.5\ns4,3.0\nbad,0\n");
    const std::string b =
        dir.file("b.csv", "sequence,value\ns2,2.02\ns1,0.99\ns4,3.03\ns3,0.505\nbad,1\n");
    const auto r =
        run_stats({"tost", "--baseline", a, "--treatment", b, "--margin", "0.05", "--json"});
    ASSERT_EQ(r.code, 0) << r.err;
    auto json = parse_json(r.out);
    ASSERT_TRUE(json.ok()) << json.error() << "\n" << r.out;
    auto direct = tost_log_ratio({1.0, 2.0, 0.5, 3.0}, {0.99, 2.02, 0.505, 3.03});
    ASSERT_TRUE(direct.ok());
    EXPECT_EQ(json->find("n")->number, 4.0);
    EXPECT_DOUBLE_EQ(json->find("p")->number, direct->p);
    EXPECT_DOUBLE_EQ(json->find("p_lower")->number, direct->p_lower);
    EXPECT_DOUBLE_EQ(json->find("p_upper")->number, direct->p_upper);
    EXPECT_DOUBLE_EQ(json->find("mean_effect_pct")->number, direct->mean_effect_pct);
    const JsonValue* ci = json->find("ci90_pct");
    ASSERT_TRUE(ci != nullptr && ci->is_array() && ci->array.size() == 2u);
    EXPECT_DOUBLE_EQ(ci->array[0].number, direct->ci_lo_pct);
    EXPECT_DOUBLE_EQ(ci->array[1].number, direct->ci_hi_pct);
    ASSERT_EQ(json->find("excluded")->array.size(), 1u);
    EXPECT_EQ(json->find("excluded")->array[0].find("reason")->string, "not positive");
    EXPECT_NE(r.err.find("'bad' left out"), std::string::npos) << r.err;

    const auto table = run_stats({"tost", "--baseline", a, "--treatment", b});
    ASSERT_EQ(table.code, 0);
    EXPECT_NE(table.out.find("mean effect"), std::string::npos);
    EXPECT_NE(table.out.find("equivalent within +-5%"), std::string::npos) << table.out;
}

TEST(CmdStats, ErrorsAreClearAndUsageIsExitTwo) {
    const TempDir dir;
    const std::string a = dir.file("a.csv", "sequence,value\ns1,1.0\ns2,2.0\ns3,3.0\n");
    const std::string b = dir.file("b.csv", "sequence,value\ns1,1.0\ns2,2.0\ns4,3.0\n");
    const std::string bad = dir.file("bad.csv", "sequence,value\ns1,1.0\ns2,two\n");
    const std::string one = dir.file("one.csv", "sequence,value\ns1,1.5\n");

    auto r = run_stats({"tost", "--baseline", a, "--treatment", bad});
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find(bad + ":3: value 'two' is not a number"), std::string::npos) << r.err;

    r = run_stats({"tost", "--baseline", a, "--treatment", b});
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("sequence 's3' is missing from treatment"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("--intersect"), std::string::npos);
    r = run_stats({"tost", "--baseline", a, "--treatment", b, "--intersect", "--json"});
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(parse_json(r.out)->find("n")->number, 2.0);

    r = run_stats({"tost", "--baseline", a, "--treatment", one, "--intersect"});
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("at least 2 pairs, got 1"), std::string::npos) << r.err;
    r = run_stats({"wilcoxon", "--a", one, "--b", one});
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("at least 2 pairs"), std::string::npos) << r.err;

    EXPECT_EQ(run_stats({"tost", "--baseline", a}).code, 2);
    EXPECT_EQ(run_stats({"tost", "--baseline", a, "--treatment", a, "--margin", "-1"}).code, 2);
    EXPECT_EQ(run_stats({"tost", "--bogus"}).code, 2);
    EXPECT_EQ(run_stats({"wilcoxon", "--a", a, "--b", a, "--exact-max-n", "99"}).code, 2);
    EXPECT_EQ(run_stats({}).code, 2);
    for (const char* sub : {"tost", "wilcoxon", "interaction"}) {
        const auto help = run_stats({sub, "--help"});
        EXPECT_EQ(help.code, 0);
        EXPECT_NE(help.out.find(std::string("usage: plumb stats ") + sub), std::string::npos);
    }
    EXPECT_NE(run_stats({"--help"}).out.find("plumb stats DIR"), std::string::npos);
    EXPECT_EQ(run_stats({dir.str() + "/absent"}).code, 1);
}

TEST(CmdStats, WilcoxonAndInteractionJson) {
    const TempDir dir;
    const std::string a = dir.file("a.csv", "sequence,value\nq,1\nr,2\ns,3\nt,4\nu,5\n");
    // B - A = {1, 2, -3, 4, 5}: the hand-checked exact case.
    const std::string b = dir.file("b.csv", "sequence,value\nq,2\nr,4\ns,0\nt,8\nu,10\n");
    auto r = run_stats({"wilcoxon", "--a", a, "--b", b, "--json"});
    ASSERT_EQ(r.code, 0) << r.err;
    auto json = parse_json(r.out);
    ASSERT_TRUE(json.ok());
    EXPECT_EQ(json->find("method")->string, "exact");
    EXPECT_DOUBLE_EQ(json->find("p")->number, 10.0 / 32.0);
    EXPECT_EQ(json->find("w_plus")->number, 12.0);

    const std::string o = dir.file("o.csv", "sequence,value\ns1,1\ns2,2\ns3,3\n");
    const std::string g = dir.file("g.csv", "sequence,value\ns1,1.5\ns2,2\ns3,3\n");
    const std::string ba = dir.file("ba.csv", "sequence,value\ns1,1\ns2,2.5\ns3,3\n");
    const std::string gba = dir.file("gba.csv", "sequence,value\ns3,3.5\ns1,2\ns2,3\n");
    r = run_stats(
        {"interaction", "--online", o, "--fixg", g, "--fixba", ba, "--fixgba", gba, "--json"});
    ASSERT_EQ(r.code, 0) << r.err;
    json = parse_json(r.out);
    ASSERT_TRUE(json.ok());
    EXPECT_NEAR(json->find("interaction")->find("median")->number, 0.5, 1e-15);
    EXPECT_DOUBLE_EQ(json->find("wilcoxon")->find("p")->number, 0.25);
    EXPECT_EQ(json->find("per_sequence")->array.size(), 3u);
    r = run_stats({"interaction", "--online", o, "--fixg", g, "--fixba", ba, "--fixgba", gba});
    ASSERT_EQ(r.code, 0);
    EXPECT_NE(r.out.find("D(g,ba)"), std::string::npos);
}

TEST(CmdStats, DirectoryTableShowsResetsAndComparisons) {
    const TempDir dir;
    const char* seqs[] = {"a", "b", "c"};
    const double online[] = {1.0, 2.0, 3.0};
    const double fixg[] = {1.01, 1.99, 3.02};
    for (int i = 0; i < 3; ++i) {
        const std::string s = seqs[i];
        dir.file("on_" + s + "/manifest.json",
                 manifest("/b/" + s + ".bag", "online", "ok", online[i], online[i] / 4));
        dir.file("g_" + s + "/manifest.json",
                 manifest("/b/" + s + ".bag", "fix_g", "ok", fixg[i], fixg[i] / 4));
        dir.file("gba_" + s + "/manifest.json",
                 manifest("/b/" + s + ".bag", "fix_g_ba", i == 0 ? "R" : "ok", 2 * online[i],
                          online[i]));
    }
    auto r = run_stats({dir.str(), "--margin", "0.05"});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("fix_g_ba"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("a: no fix_g_ba value"), std::string::npos) << r.out;
    r = run_stats({"--margin=0.02", dir.str(), "--json"});
    ASSERT_EQ(r.code, 0) << r.err;
    auto json = parse_json(r.out);
    ASSERT_TRUE(json.ok()) << json.error();
    EXPECT_EQ(json->find("margin")->number, 0.02);
    EXPECT_EQ(json->find("layouts")->find("fix_g_ba")->find("resets")->number, 1.0);
    const auto& cmps = json->find("comparisons")->array;
    ASSERT_EQ(cmps.size(), 4u);
    EXPECT_EQ(cmps[0].find("layout")->string, "fix_g");
    EXPECT_EQ(cmps[0].find("n")->number, 3.0);
    EXPECT_EQ(cmps[2].find("layout")->string, "fix_g_ba");
    EXPECT_EQ(cmps[2].find("n")->number, 2.0);
    // ln(2) = +100% on both remaining sequences, exactly: no spread, outside the margin.
    EXPECT_NEAR(cmps[2].find("mean_effect_pct")->number, 100.0, 1e-9);
    EXPECT_EQ(cmps[2].find("p")->number, 1.0);
}

}  // namespace
}  // namespace plumb::bench

// Configuration of the health monitor (DESIGN.md §3): the matched switch trigger, divergence
// limits and the reset policy. Loaded from the config's `health` section. The two choices are
// kept as the YAML spells them (the loader checks them against the row's list); the estimator
// parses them once at construction.
#pragma once

#include <string>

namespace plumb::core {

struct HealthConfig {
    // --- matched 23D -> 21D switch (g fixed at its current mean, P conditioned) ---
    // never | at_time_s | first_correction_gap_s | gravity_converged
    std::string switch_trigger = "never";
    double switch_at_time_s = 0.0;           // seconds after the first IMU sample the estimator saw
    double switch_gap_s = 1.0;               // first correction gap longer than this triggers
    double switch_gravity_sigma_deg = 0.05;  // gravity_converged: sigma of g's direction below
    double switch_gravity_duration_s = 5.0;  // ... continuously for this long
    std::string switch_conditioning = "conditioned";  // conditioned | marginal (control)

    // --- warnings (level WARN, no action) ---
    double warn_gap_s = 0.5;  // no accepted correction for longer than this

    // --- divergence: any of these resets the filter (level ERROR) ---
    double max_speed_mps = 70.0;      // |v|; 250 km/h covers road vehicles and drones
    double max_bias_acc_mps2 = 3.0;   // |b_a|; MEMS accelerometers stay well below
    double max_bias_gyr_radps = 1.0;  // |b_g|; MEMS gyros stay well below
    int min_effective_points = 5;     // a scan with fewer effective points counts as lost ...
    int max_low_point_scans = 30;     // ... and this many in a row is a divergence (3 s at 10 Hz)
    // dx^T P_prior^-1 dx of one accepted correction; clean runs reach ~2e3 (the synthetic rig's
    // first corrections), so only a jump far beyond the prior trips it.
    double max_innovation_nis = 1.0e5;
    double max_correction_gap_s = 10.0;  // no correction for longer (e.g. LiDAR absent)

    // --- reset ---
    bool reset_enabled = true;    // false: detect and report divergences, never reset
    bool reset_clear_map = true;  // rebuild the map from the last healthy pose
};

}  // namespace plumb::core

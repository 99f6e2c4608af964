// Compile-time state layouts (DESIGN.md §2). A layout is a type: its slice table gives the
// offset of each error-state block in the filter's tangent vector, or -1 when the block is
// removed. Removed quantities are constants, not zero-covariance states.
#pragma once

#include <array>
#include <string_view>

namespace plumb::core {

// Blocks of the full (23D) error state, in DESIGN.md order, then the angular velocity that only
// the IMU-free layout carries (it takes the gyro's place as a state; not in the 23D order).
enum class Block : int {
    kPos = 0,
    kRot,
    kExtRot,
    kExtPos,
    kVel,
    kBiasGyr,
    kBiasAcc,
    kGravity,
    kAngVel
};
inline constexpr int kNumBlocks = 9;

struct Slice {
    int index;  // offset in the layout's tangent vector, -1 when removed
    int dof;    // 3, or 2 for gravity on S2
};

// A layout's slice table from its block offsets (-1: the block is removed), in block order;
// every block has 3 degrees of freedom except gravity on S2 (2).
constexpr std::array<Slice, kNumBlocks> make_slices(int pos, int rot, int ext_rot, int ext_pos,
                                                    int vel, int bias_gyr, int bias_acc,
                                                    int gravity, int ang_vel) {
    return {{{pos, 3},
             {rot, 3},
             {ext_rot, 3},
             {ext_pos, 3},
             {vel, 3},
             {bias_gyr, 3},
             {bias_acc, 3},
             {gravity, 2},
             {ang_vel, 3}}};
}

// Degrees of freedom of the blocks a table keeps: the layout's dimension.
constexpr int live_dof(const std::array<Slice, kNumBlocks>& slices) {
    int sum = 0;
    for (const auto& s : slices) sum += s.index >= 0 ? s.dof : 0;
    return sum;
}

template <bool kEstimateExtrinsic, bool kEstimateBiasAcc, bool kEstimateGravity>
struct Layout {
    static constexpr bool kHasExt = kEstimateExtrinsic;
    static constexpr bool kHasBa = kEstimateBiasAcc;
    static constexpr bool kHasG = kEstimateGravity;
    static constexpr bool kHasImu = true;  // propagated by IMU samples

    static constexpr int kPos = 0;
    static constexpr int kRot = 3;
    static constexpr int kExtRot = kHasExt ? 6 : -1;
    static constexpr int kExtPos = kHasExt ? 9 : -1;
    static constexpr int kVel = kHasExt ? 12 : 6;
    static constexpr int kBiasGyr = kVel + 3;
    static constexpr int kBiasAcc = kHasBa ? kBiasGyr + 3 : -1;
    static constexpr int kGravity = kHasG ? kBiasGyr + 3 + (kHasBa ? 3 : 0) : -1;
    static constexpr int kAngVel = -1;
    static constexpr int kDim = 23 - (kHasExt ? 0 : 6) - (kHasBa ? 0 : 3) - (kHasG ? 0 : 2);
    // Process noise: gyro, acc white noise, gyro bias walk, and acc bias walk when estimated.
    static constexpr int kNoiseDim = kHasBa ? 12 : 9;
    // Columns of the point-to-plane Jacobian that can be non-zero (p, theta, extR, extT).
    static constexpr int kMeasDim = kHasExt ? 12 : 6;

    static constexpr std::array<Slice, kNumBlocks> kSlices =
        make_slices(kPos, kRot, kExtRot, kExtPos, kVel, kBiasGyr, kBiasAcc, kGravity, kAngVel);
    static_assert(live_dof(kSlices) == kDim, "slice table and dimension disagree");
    static_assert(kMeasDim <= kDim, "measurement block must fit the state");
};

// The IMU-free layout (Point-LIO's `imu_en: false`): x = (p, R, v, w) with w the body-frame
// angular velocity, propagated by a constant-velocity prior whose process noise is white linear
// and angular acceleration (docs/design.md 4.3). No extrinsic (the body is the LiDAR frame, or
// a configured constant), no biases, no gravity.
struct LayoutLidarOnly {
    static constexpr bool kHasExt = false;
    static constexpr bool kHasBa = false;
    static constexpr bool kHasG = false;
    static constexpr bool kHasImu = false;

    static constexpr int kPos = 0;
    static constexpr int kRot = 3;
    static constexpr int kExtRot = -1;
    static constexpr int kExtPos = -1;
    static constexpr int kVel = 6;
    static constexpr int kBiasGyr = -1;
    static constexpr int kBiasAcc = -1;
    static constexpr int kGravity = -1;
    static constexpr int kAngVel = 9;
    static constexpr int kDim = 12;
    static constexpr int kNoiseDim = 6;  // white linear and angular acceleration
    static constexpr int kMeasDim = 6;

    static constexpr std::array<Slice, kNumBlocks> kSlices =
        make_slices(kPos, kRot, kExtRot, kExtPos, kVel, kBiasGyr, kBiasAcc, kGravity, kAngVel);
};
static_assert(live_dof(LayoutLidarOnly::kSlices) == LayoutLidarOnly::kDim,
              "slice table and dimension disagree");

using LayoutOnline = Layout<true, true, true>;          // 23D
using LayoutFixG = Layout<true, true, false>;           // 21D
using LayoutFixBa = Layout<true, false, true>;          // 20D
using LayoutFixGBa = Layout<true, false, false>;        // 18D
using LayoutOnlineNoExt = Layout<false, true, true>;    // 17D
using LayoutFixGNoExt = Layout<false, true, false>;     // 15D
using LayoutFixBaNoExt = Layout<false, false, true>;    // 14D
using LayoutFixGBaNoExt = Layout<false, false, false>;  // 12D

static_assert(LayoutOnline::kDim == 23 && LayoutFixG::kDim == 21 && LayoutFixBa::kDim == 20 &&
              LayoutFixGBa::kDim == 18);
static_assert(LayoutOnlineNoExt::kDim == 17 && LayoutFixGNoExt::kDim == 15 &&
              LayoutFixBaNoExt::kDim == 14 && LayoutFixGBaNoExt::kDim == 12);
static_assert(LayoutLidarOnly::kDim == 12);

// Run-time names, as used by `estimator.layout` in the config.
enum class LayoutId : int {
    kOnline = 0,
    kFixG,
    kFixBa,
    kFixGBa,
    kOnlineNoExt,
    kFixGNoExt,
    kFixBaNoExt,
    kFixGBaNoExt,
    kLidarOnly,  // no IMU: constant-velocity prior
};
inline constexpr int kNumLayouts = 9;

constexpr std::string_view layout_name(LayoutId id) {
    constexpr std::array<std::string_view, kNumLayouts> kNames = {
        "online",      "fix_g",        "fix_ba",         "fix_g_ba",  "online_noext",
        "fix_g_noext", "fix_ba_noext", "fix_g_ba_noext", "lidar_only"};
    return kNames[static_cast<int>(id)];
}

// Parses a layout name; returns false for an unknown name.
constexpr bool parse_layout(std::string_view name, LayoutId* out) {
    for (int i = 0; i < kNumLayouts; ++i) {
        if (layout_name(static_cast<LayoutId>(i)) == name) {
            *out = static_cast<LayoutId>(i);
            return true;
        }
    }
    return false;
}

constexpr int layout_dim(LayoutId id) {
    constexpr std::array<int, kNumLayouts> kDims = {23, 21, 20, 18, 17, 15, 14, 12, 12};
    return kDims[static_cast<int>(id)];
}

// False for the layout that runs without an IMU.
constexpr bool layout_uses_imu(LayoutId id) { return id != LayoutId::kLidarOnly; }

}  // namespace plumb::core

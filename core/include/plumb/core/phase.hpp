// Timing hook. The core owns no clock: a caller that wants per-phase timings passes an
// observer and reads its own clock at the boundaries (called a few times per scan, never
// per point).
#pragma once

namespace plumb::core {

enum class Phase : int { kPropagate = 0, kDeskew, kMatch, kJacobian, kSolve, kMapUpdate };
inline constexpr int kNumPhases = 6;

class PhaseObserver {
  public:
    virtual void on_phase(Phase phase, bool begin) noexcept = 0;

  protected:
    PhaseObserver() = default;
    PhaseObserver(const PhaseObserver&) = default;
    PhaseObserver& operator=(const PhaseObserver&) = default;
    ~PhaseObserver() = default;
};

// RAII bracket for a phase; a null observer costs one branch.
class PhaseScope {
  public:
    PhaseScope(PhaseObserver* observer, Phase phase) noexcept : observer_(observer), phase_(phase) {
        if (observer_ != nullptr) observer_->on_phase(phase_, true);
    }
    ~PhaseScope() {
        if (observer_ != nullptr) observer_->on_phase(phase_, false);
    }
    PhaseScope(const PhaseScope&) = delete;
    PhaseScope& operator=(const PhaseScope&) = delete;

  private:
    PhaseObserver* observer_;
    Phase phase_;
};

}  // namespace plumb::core

#pragma once
// The divergence guard (issue 14): when the tracking error keeps growing beyond its bounds, stop
// following the reference.
//
// Fed the tracking errors of every cycle that follows a reference (position |p − p_r|, velocity
// |v − v_r|, attitude = the angle between the body's and the reference's thrust axes: the body is
// symmetric about it, a yaw error is harmless), the guard watches the largest of the three ratios
// error / bound. An episode begins at the first cycle whose ratio exceeds 1 and ends at the first
// one that does not. The guard trips when an episode has lasted `time_s` and the ratio has not come
// down over it (now ≥ its value at the episode's start: the error is still growing or stuck), or
// when the ratio stays above `hard_factor` for `time_s` whatever its trend. A converging error
// (a restart joining its plan, the end of a disturbance) keeps shrinking and never trips it.
// What the tracker then does (brake to a hover from the measured state, resume only on a fresh
// trajectory that starts near the vehicle) is TrackerCore's; see tracker_core.hpp.
// A pure state machine: no clocks, no allocation.

#include <cstdint>

#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/status.hpp"

namespace tn::control {

struct GuardOptions {
  bool enabled = true;         ///< YAML `enabled`.
  double position_m = 0.4;     ///< YAML `position`: bound on |p − p_ref| [m], (0, 100].
  double velocity_mps = 1.0;   ///< YAML `velocity`: bound on |v − v_ref| [m/s], (0, 100].
  double attitude_deg = 40.0;  ///< YAML `attitude`: bound on the thrust-axis error angle [deg], (0, 180].
  double time_s = 0.2;         ///< YAML `time`: how long an excess must last [s], (0, 10].
  double hard_factor = 2.0;    ///< YAML `hard_factor`: ratio that trips after time_s even if shrinking, [1, 100].
  /// YAML `max_tilt`: the vehicle tilted beyond this (no plan flies it; the MPC rolling over on a
  /// reference it cannot fly) for `tilt_time` trips at once, whatever the errors [deg], (0, 180].
  double max_tilt_deg = 85.0;
  double tilt_time_s = 0.03;         ///< YAML `tilt_time` [s], (0, 10].
  double resume_position_m = 0.3;    ///< YAML `resume.position`: a fresh plan must start this near [m], (0, 100].
  double resume_velocity_mps = 0.5;  ///< YAML `resume.velocity`: ... and this near in velocity [m/s], (0, 100].

  /// Keys (all optional): enabled, position [m], velocity [m/s], attitude [deg], time [s],
  /// hard_factor, max_tilt [deg], tilt_time [s], resume.position [m], resume.velocity [m/s].
  Status load(const ConfigNode& node);
  Status validate() const;
};

/// Which bound an episode is about.
enum class GuardQuantity { kNone, kPosition, kVelocity, kAttitude, kTilt };
const char* to_string(GuardQuantity q);

struct GuardTrip {
  bool tripped = false;  ///< This update tripped the guard.
  GuardQuantity quantity = GuardQuantity::kNone;
  double value = 0;       ///< The error that tripped it [m, m/s or deg].
  double bound = 0;       ///< Its bound [same unit].
  double duration_s = 0;  ///< How long the episode had lasted [s].
};

class DivergenceGuard {
 public:
  explicit DivergenceGuard(const GuardOptions& o = {}) : opt_(o) {}
  /// One cycle's errors at time `now`; `following` = false (braking, hovering, no reference)
  /// ends any episode and never trips.
  /// `tilt_rad`: the vehicle's own tilt (body z from the vertical), against `max_tilt`.
  const GuardTrip& update(TimeNs now, bool following, double position_err_m, double velocity_err_mps,
                          double attitude_err_rad, double tilt_rad = 0.0);
  /// Ends the current episode (after a trip, or a new reference).
  void reset() {
    in_episode_ = false;
    tilted_ = false;
  }
  const GuardOptions& options() const { return opt_; }
  /// Largest error ratio of the last update (error / bound; > 1: beyond a bound).
  double ratio() const { return ratio_; }

 private:
  GuardOptions opt_;
  bool in_episode_ = false;
  TimeNs episode_start_ = 0;
  double start_ratio_ = 0, ratio_ = 0;
  bool hard_all_along_ = false;
  bool tilted_ = false;
  TimeNs tilt_start_ = 0;
  GuardTrip trip_;
};

}  // namespace tn::control

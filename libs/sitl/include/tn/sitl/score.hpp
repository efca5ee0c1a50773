#pragma once
// Scoring a flight from what was observed (pure functions, no processes, no DDS): tracking errors
// against the active plan (overall and within a band around each gap's wall plane), planning
// statistics, how fluently it flew (flown length, progress reversals, recoveries, attempt success)
// and its ratios against an offline plan of the same mission.
#include <Eigen/Core>
#include <cmath>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "tn/map/world.hpp"
#include "tn/planner/receding.hpp"
#include "tn/sitl/observation.hpp"

namespace tn::sitl {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Median of `v` (the mean of the two middle values for an even count); NaN when empty.
double median(std::vector<double> v);

/// The reference position at sim time t: the newest plan (highest id) received and started by t, as
/// the tracker's supervisor promotes them, held at its end point past its end; none before the first.
std::optional<Eigen::Vector3d> reference_at(const std::vector<Plan>& plans, TimeNs t);

/// One ground-truth sample against the reference (a row of truth.csv).
struct TrackedSample {
  TruthSample truth;
  std::optional<Eigen::Vector3d> reference;
  bool in_gap = false;  ///< Within the band of some gap's wall plane.
};
/// Every ground-truth sample with its reference; `band_m`: half-width of a gap's zone [m].
std::vector<TrackedSample> track(const Observation& obs, const std::vector<map::Gap>& gaps, double band_m);

struct TrackingScore {
  double rms_m = kNaN;      ///< RMS of |truth − reference| over samples with a reference.
  double gap_rms_m = kNaN;  ///< The same within the gaps' bands.
  double gap_max_m = kNaN;
  std::size_t gap_samples = 0;
};
TrackingScore score_tracking(const std::vector<TrackedSample>& samples);

/// Stage times of the succeeded attempts [ms], medians.
struct StageMedians {
  double lqmt = kNaN, search = kNaN, corridor = kNaN, se3 = kNaN, r3 = kNaN, verify = kNaN, refine = kNaN;
};
struct PlanningScore {
  std::size_t failures = 0;         ///< Attempts with state FAILED.
  double median_ms = kNaN;          ///< Total time of the succeeded attempts.
  double attempt_median_ms = kNaN;  ///< Total time of every attempt (succeeded or failed).
  StageMedians stages;
  int recoveries = 0;                  ///< Episodes from a status marked with a recovery to the next plain success.
  double attempt_success_rate = kNaN;  ///< Succeeded / (succeeded + failed).
};
PlanningScore score_planning(const std::vector<StatusRow>& status);

/// Sim-time intervals [begin, end) of the planner's recoveries: from a status marked with a recovery
/// until the next succeeded one that is not (end = max while still recovering).
std::vector<std::pair<TimeNs, TimeNs>> recovery_intervals(const std::vector<StatusRow>& status);

/// The flown path between t0 and t_end [sim ns].
struct ProgressScore {
  double flown_length_m = 0;
  /// The distance still to go along the mission (to the current waypoint, then waypoint to
  /// waypoint) growing by more than `kReversalThreshold_m`, outside the recoveries.
  int reversals = 0;
};
inline constexpr double kReversalThreshold_m = 0.5;
/// `mission` null: the length only.
ProgressScore score_progress(const std::vector<TruthSample>& truth, const planner::Mission* mission,
                             const std::vector<StatusRow>& status, TimeNs t0, TimeNs t_end);

/// An offline plan of the mission on the world's full cloud.
struct OfflinePlan {
  double duration_s = kNaN, length_m = kNaN;
  std::string note = "ok";  ///< "ok" or why there is none.
};

/// What scoring needs besides the observation.
struct ScoreInputs {
  const planner::Mission* mission = nullptr;  ///< Null: the mission file did not load.
  std::optional<map::WorldInfo> world;        ///< Goal, gaps (from the world YAML).
  double gap_band_m = 0.5;                    ///< Half-width of a gap's zone around its wall plane [m].
  long contacts = -1;                         ///< From the driver's summary; -1 unknown.
  OfflinePlan offline;
};

struct FlightScore {
  bool reached = false;
  long contacts = -1;
  TimeNs t0 = 0, t_end = 0;  ///< First plan's start; the goal (or the last clock sample).
  double flight_s = 0;       ///< t_end − t0 [s]; 0 without a plan.
  std::size_t replans = 0;   ///< Plans published.
  TrackingScore tracking;
  PlanningScore planning;
  ProgressScore progress;
  OfflinePlan offline;
  double time_ratio = kNaN;    ///< flight_s / offline duration, when reached.
  double length_ratio = kNaN;  ///< flown / offline length, when reached.
  double goal_distance_m = kNaN, first_plan_s = kNaN, first_wall_scan_s = kNaN, start_wall_distance_m = kNaN;
  Eigen::Vector3d final_position = Eigen::Vector3d::Constant(kNaN);
};
/// `obs.plans` in any order. `samples`: track(obs, ...) (also written to truth.csv).
FlightScore score_flight(const Observation& obs, const std::vector<TrackedSample>& samples, const ScoreInputs& in);

/// The vehicle's contacts from tn-driver's log: the last `DRIVER {... "contacts": N ...}` line; -1 if none.
long contacts_from_driver_log(std::string_view log_text);

}  // namespace tn::sitl

#pragma once
// The tn-planner daemon's policy, free of any transport: one tick(inputs, now) per loop iteration
// takes what arrived (mission, planning map, odometry), decides whether to plan (RecedingPlanner),
// and returns what to publish (at most one verified plan, its status, a goal-reached status) and
// the heartbeat's state and counters. The daemon only wires topics to it (apps/tn-planner).
//
// Policy beyond RecedingPlanner's:
//   * plan ids: `plan_id_base` + the attempt counter (the daemon passes its start time in µs, so
//     ids keep increasing across restarts: the tracker takes only newer ones);
//   * no committed plan (first start, or a restart mid-flight) while the vehicle moves faster than
//     receding.stop_speed: wait until it is at rest (the first plan starts at rest where it is);
//   * a plan finished after its own start time is never committed or published (RecedingPlanner
//     reads the node's clock before committing);
//   * a new mission replaces the running one; the goal-reached status goes out once per mission.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tn/core/clock.hpp"
#include "tn/core/status.hpp"
#include "tn/planner/receding.hpp"

namespace tn::planner {

struct PlannerNodeInputs {
  std::optional<Mission> mission;       ///< Replaces the running mission (already checked by the caller).
  std::optional<map::DualMap> map;      ///< The newest planning map.
  std::optional<traj::State> odometry;  ///< The newest vehicle state estimate ...
  TimeNs odometry_stamp_ns = 0;         ///< ... and its stamp [ns].
};

/// A verified plan to publish on tn/trajectory.
struct NodePlan {
  traj::Trajectory traj;
  std::uint64_t plan_id = 0;
  TimeNs start_time_ns = 0;  ///< tn clock time of t = 0 [ns].
  TimeNs stamp_ns = 0;       ///< When planning finished [ns].
  double v_max_mps = 0;      ///< The speed limit it was planned with (mission limit or the vehicle's).
};

/// One tn/planner/status sample.
struct NodeStatus {
  enum class State { kSucceeded, kFailed, kGoalReached };
  State state = State::kFailed;
  std::uint64_t plan_id = 0, mission_id = 0;
  TimeNs stamp_ns = 0;
  std::map<std::string, double> timing_s;  ///< The planner's stage times [s].
  double total_s = 0;                      ///< Wall time of the attempt [s].
  std::vector<bool> segment_se3;           ///< Per colliding segment: SE(3) (true) or R3.
  std::string reason;                      ///< "[trigger] why" on failure.
  std::string recovery;                    ///< RecedingOutcome::recovery.
};

struct PlannerNodeOutputs {
  std::optional<NodePlan> plan;
  std::vector<NodeStatus> status;  ///< In publication order.
  /// The map that inputs.map replaced, handed back so that its storage can be reused for a later
  /// map (PlanningMapIngest::ingest) rather than freed and allocated again.
  std::optional<map::DualMap> replaced_map;
};

class PlannerNode {
 public:
  /// `clock` is the tn clock (SITL: the simulator's); it must outlive the node.
  static Expected<std::unique_ptr<PlannerNode>> create(const VehicleConfig& vehicle, const PlannerOptions& planner,
                                                       const RecedingOptions& receding, const Clock& clock,
                                                       std::uint64_t plan_id_base);
  ~PlannerNode();

  /// One loop iteration at tn time `now`: applies the inputs, plans when due, returns what to publish.
  PlannerNodeOutputs tick(PlannerNodeInputs in, TimeNs now);

  /// The heartbeat's detail line (state and counters) and whether the node is degraded (the last
  /// attempt failed) or still starting (no map yet).
  std::string heartbeat_detail() const;
  bool starting() const { return !rp_->has_map(); }
  bool degraded() const { return rp_->state() == RecedingState::kFailed; }

  const RecedingPlanner& receding() const { return *rp_; }
  std::uint64_t published() const { return published_; }
  std::uint64_t failures() const { return failures_; }
  std::uint64_t mission_id() const { return mission_id_; }
  /// Counters the daemon adds to the heartbeat (its map thread's and subscribers').
  void set_extra_detail(std::string s) { extra_detail_ = std::move(s); }
  /// Records a rejected mission (e.g. a bad mission-file edit) for the heartbeat.
  void note_error(std::string s) { last_error_ = std::move(s); }
  /// Called in tick() right before a planning step that is due (after the inputs were applied and
  /// the step's time `now` was fixed): the daemon's debug hook that makes plans slow
  /// ($TN_DEBUG_PLAN_DELAY_S). Empty: nothing.
  void set_before_step(std::function<void(TimeNs now)> f) { before_step_ = std::move(f); }

 private:
  PlannerNode(const VehicleConfig& vehicle, std::unique_ptr<RecedingPlanner> rp, const Clock& clock,
              std::uint64_t plan_id_base);
  NodeStatus status_of(const RecedingOutcome& o, TimeNs stamp) const;

  VehicleConfig vehicle_;
  std::unique_ptr<RecedingPlanner> rp_;
  const Clock& clock_;
  std::uint64_t id_base_;
  std::uint64_t mission_id_ = 0;
  bool goal_reported_ = false;
  bool have_odom_ = false, waiting_logged_ = false;
  double odom_speed_ = 0;
  std::uint64_t maps_ = 0, published_ = 0, failures_ = 0;
  double map_ms_ = 0, check_ms_ = 0;
  std::string last_error_, extra_detail_;
  std::function<void(TimeNs)> before_step_;
};

}  // namespace tn::planner

#pragma once
// Receding-horizon planning around tn::planner::Planner (the paper's online loop, Ren, Liang et al.,
// ICRA 2023, Sec. V): the tn-planner daemon's logic, free of any transport.
//
// The RecedingPlanner holds the mission (waypoints), the newest planning map (a DualMap rebuilt
// from an occupancy snapshot, unknown = occupied), the latest vehicle state, and the COMMITTED
// trajectory (the last one published, with its start time on the tn clock). Each step(now):
//   * decides whether to (re)plan — no plan yet; the committed plan became unsafe in the newest map
//     (checked at once in set_map); the vehicle travelled `replan_distance_m` since the last plan's
//     start; the committed plan is older than `max_plan_age_s`; an intermediate waypoint was passed;
//     a retry after a failure;
//   * picks the start state: the committed trajectory's state at now + expected planning latency
//     (continuous in p, v, a, j with what the tracker flies), or — for the first plan — the vehicle's
//     odometry position at rest (hover);
//   * picks the local goal: on the straight way to the current waypoint, at most `horizon_m` from the
//     start, clipped to the map window and pulled back (and sideways, within goal_search_radius_m)
//     until the body sphere there lies in KNOWN free space (the inflated HRM free, no
//     obstacle or frontier point within r + verifier margin + cell covering radius + goal_clearance_m);
//   * calls Planner::plan with the goal at REST (v = a = j = 0): every committed plan ends stopped in
//     known free space, so a vehicle that receives no newer plan stops safely;
//   * on success the new plan replaces the committed one from its start time on (stitching); on
//     failure the committed plan is kept, the next try is after retry_period_s with a local goal
//     nearer by failure_shrink (reset after a success), and the outcome says why.
// Not thread-safe: one owner thread (the daemon's planning thread).

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/status.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/dual_map.hpp"
#include "tn/map/occupancy.hpp"
#include "tn/map/planning_map.hpp"
#include "tn/planner/planner.hpp"
#include "tn/trajectory/trajectory.hpp"

namespace tn::planner {
namespace internal {
class FloodGoalSearch;
}

/// A mission: waypoints to fly through in order (config/missions/*.yaml, or the tn/mission topic).
///
///   name: maze3                 # optional, for logs
///   id: 1                       # optional, [0, 2^53]; a new id replaces a running mission
///   speed_limit: 3.0            # optional [m/s], (0, 30]; lower than the vehicle's v_max
///   waypoint_radius: 0.5        # optional [m], (0, 10]: an intermediate waypoint counts as passed
///   goal_radius: 0.3            # optional [m], (0, 10]: the last waypoint counts as reached
///   waypoints:                  # at least one; world ENU [m]
///     - {p: [4.0, 0.0, 1.5]}
///     - {p: [14.0, 0.0, 1.5]}
struct Mission {
  std::string name;
  std::uint64_t id = 1;
  std::vector<Eigen::Vector3d> waypoints;  ///< [m] world ENU; the last one is the goal.
  double speed_limit_mps = 0.0;            ///< [m/s]; 0: the vehicle's v_max. (0, 30] when set.
  double waypoint_radius_m = 0.5;          ///< [m], (0, 10].
  double goal_radius_m = 0.3;              ///< [m], (0, 10].

  /// Reads the keys above; waypoint errors name file, line and field ("waypoints[1].p").
  Status load(const ConfigNode& node);
  /// At least one finite waypoint, radii and limit in range.
  Status validate(const std::string& where = "mission") const;
};

/// Loads, validates and rejects unknown keys; errors name the file, line and field.
Expected<Mission> load_mission(const std::string& path);
/// Same from YAML text; `name` stands for the file in messages.
Expected<Mission> parse_mission(const std::string& yaml, const std::string& name);

struct RecedingOptions {
  double horizon_m = 15.0;           ///< Local goal at most this far from the start [m], (0, 100] (paper: 15 m).
  double replan_distance_m = 1.0;    ///< Replan after the vehicle moved this far since the last plan [m], (0, 100].
  double planning_latency_s = 0.05;  ///< Expected planning latency on the tn clock [s], [0, 5].
  /// Adapt the expected latency: max(planning_latency_s, latency_factor · EMA of the reported latencies).
  bool adapt_latency = true;
  double latency_factor = 1.5;        ///< [-], [1, 10].
  double max_latency_s = 0.5;         ///< Cap of the adapted latency [s], [planning_latency_s, 5].
  double max_plan_age_s = 1.0;        ///< Replan at least this often while flying a mission [s]; 0 = never. [0, 60].
  double retry_period_s = 0.25;       ///< After a failed plan, wait this long [s], [0, 10].
  double failure_shrink = 0.6;        ///< After a failure the local goal reach is scaled by this [-], (0, 1].
  double min_reach_fraction = 0.1;    ///< The shrinking stops at this fraction of the horizon [-], (0, 1].
  double goal_step_m = 0.1;           ///< Pull-back step of the local goal along the way [m], [0.01, 2].
  double goal_search_radius_m = 1.0;  ///< Sideways search around each pull-back point [m], [0, 5].
  double goal_clearance_m = 0.05;     ///< Extra clearance of the local goal [m], [0, 2].
  double min_goal_distance_m = 0.3;   ///< A local goal nearer than this to the start is no progress [m], [0, 10].
  double window_margin_m = 0.3;       ///< The local goal keeps r + this from the map window's faces [m], [0, 5].
  /// A local goal pulled back from the horizon (an obstacle or unknown space on the way) is pulled
  /// back this much further, if that is still admissible and beyond min_goal_distance_m: a vehicle
  /// that stops there keeps room to accelerate into a gap (an SE(3) plan from rest right in front of
  /// a wall rarely converges). [m], [0, 10]; 0 = off.
  double standoff_m = 0.0;
  /// When the straight way is blocked before the reach: also search a lattice of this step over the
  /// full horizon (±2 m sideways, ±1.5 m up/down) for the admissible point with the most progress
  /// towards the waypoint (progress − 0.5 · offset), e.g. behind a wall, seen through its gap; it wins
  /// when it gets farther than the pulled-back straight goal. [m], [0, 2]; 0 = off.
  double goal_lattice_step_m = 0.0;
  /// After this many failed attempts in a row with the vehicle at rest, the next local goal is up to
  /// `retreat_m` back, away from the waypoint (in known free space). [-], [0, 1000]; 0 = never.
  int retreat_after = 0;
  double retreat_m = 1.0;  ///< [m], [0, 10].
  /// When a plan fails in a narrow place's SE(3) sub-problem, the next local goal is the point this
  /// far before that place along its HRS path (admissible, at rest): the plan after it starts lined
  /// up with the gap, with a straight run-up, instead of from wherever the vehicle stopped (often
  /// off to the side or below the gap, where SE(3) from rest rarely converges). [m], [0, 10]; 0 = off.
  double approach_m = 0.0;
  /// Start that line-up at the first such failure while the vehicle is still more than approach_m
  /// + 0.5 m before the gap (along its axis), not only once the vehicle is about to stop. Off by default.
  bool early_line_up = false;
  /// When no admissible local goal makes progress and a wall blocks the straight way within 4 m,
  /// the local goal is the standoff on the axis of the nearest gap the known free space leads
  /// through past that wall (however far aside; its cone behind may hold no goal yet). Off by default.
  bool gap_beyond_wall = false;
  /// With gap_beyond_wall: line up with that gap also when the best admissible goal lies before the
  /// wall (not 0.3 m past its plane), not only when no goal makes 1 m of progress. Off by default.
  bool gap_before_goal = false;
  /// A gap pass's line-up ends (and the plan through starts) once the committed state is within
  /// arrival_radius of the standoff below arrival_speed, not only at rest there. Off by default.
  bool pass_on_arrival = false;
  double arrival_radius_m = 0.3;   ///< ... within this of the standoff [m], (0, 2].
  double arrival_speed_mps = 1.0;  ///< ... below this speed [m/s], (0, 5].
  /// On the way to a gap pass's standoff, try the plan through the gap from the moving state as soon
  /// as a goal behind it on its axis is admissible (at most 4 tries per gap, 0.3 s apart, each
  /// counted as an attempt; a failed one keeps the committed approach), instead of braking at the
  /// standoff first. Off by default.
  bool pass_early = false;
  /// A gap pass's plan whose path swings off the gap's axis, before the gap, by more than this
  /// beyond the start's own offset is not committed (a wind-up detour) [m], [0, 10]; 0 = off.
  /// After two such plans (or backtracking ones) from the standoff, the next one is taken.
  double pass_swing_m = 0.0;
  /// ... or that goes back along the axis, before the gap, by more than this [m], [0, 10]; 0 = off.
  double pass_backtrack_m = 0.0;
  /// The plan through a gap pass's gap (and the check of it, committed, against each new map) does
  /// not take the frontier of unknown space within this of the gap's axis behind the wall, up to
  /// pass_tube_length, for an obstacle: seen from a standoff, the space behind a gap is known only in
  /// the cone the LiDAR sees through it, a tube too thin for the body to roll out of a tilted gap
  /// (replays of 55 failed attempts before gaps: 4 solved, 30 with the tube). Surfaces seen there stay
  /// obstacles, the plan's goal must be admissible without the tube, and its centre must not enter an
  /// unknown cell; the body may sweep into unknown space there, which the next maps show as it
  /// flies [m], [0, 2]; 0 = off.
  double pass_tube_radius_m = 0.0;
  double pass_tube_length_m = 1.5;  ///< ... from the wall's centre plane along the axis [m], [0, 5].
  /// The committed plan is found unsafe in a new map only where its body comes closer to a map point
  /// than verify.safety_margin minus this [m], [0, 0.1] (a hysteresis: every plan is verified with
  /// the full margin when planned; a gap's edges mapped a few millimetres further in as the vehicle
  /// closes in made 7 committed passes in 8 flights unsafe, each replaced from its moving state
  /// before the gap or by a stop before it).
  double unsafe_tolerance_m = 0.0;
  /// For this long after a gap pass, no plan (other than a recovery) whose path goes back through
  /// that gap (0.2 m in front of its wall) is committed [s], [0, 60]; 0 = off.
  double no_return_s = 0.0;
  /// At a gap pass's standoff, at rest, wait this long for a goal behind the gap on its axis to
  /// become known (the LiDAR looking through it) before the pass is given up [s], [0, 60].
  double look_through_s = 3.0;
  /// A gap whose pass was given up is lined up with again after this long (the map around it has
  /// changed since: a plan through that turned unsafe as the gap's edges were mapped is no proof
  /// that the gap is impassable) [s], [0, 600]; 0 = never.
  double gap_retry_after_s = 0.0;
  /// While the committed plan is safe and not finished, a new plan (not a recovery) whose path is
  /// longer than this many times the straight distance from its start to its goal, plus 2 m, is
  /// not committed (it went back through the wall just passed to reach a goal beside it,
  /// gaps10107); the committed plan is kept. [1, 100]; 0 = off.
  double max_path_stretch = 0.0;
  /// While the committed plan still has a narrow place ahead, no distance / age replans (unsafe,
  /// waypoint and mission replans still happen). Off by default.
  bool hold_through_gaps = false;
  /// The committed plan turned unsafe in a new map and the replan failed: publish instead a verified
  /// stop (a braking piece from the committed state to rest, checked by the verifier against the
  /// new map, limits included), so the tracker does not fly on into what the map now shows. The
  /// attempts go on from the stop as after any failure. Off by default.
  bool safe_stop = false;
  /// Where that hold ends: this far along the plan past the last instant of its last run of SE(3)
  /// pieces where the body sphere (r + verifier margin) would not fit (the gap) [m], [0, 10]; 0: at
  /// the end of the last SE(3) piece (which often is the plan's end: the vehicle then stops behind
  /// the gap).
  double hold_past_gap_m = 0.0;
  /// The vehicle is off its committed plan when its odometry is farther than off_plan_m (or faster
  /// or slower by off_plan_velocity_mps) from the plan's state at the odometry's stamp — the
  /// driver's failsafe braked it while the tracker was down, or the tracker's guard stopped it: the
  /// next plan then starts from the vehicle (its position extrapolated to the start time, its
  /// velocity, a = j = 0), at once, instead of from a plan the vehicle no longer flies (a restarted
  /// tracker was handed plans 2.8 m off the vehicle and its joins carried it into the ceiling).
  /// [m], [0, 10]; [m/s], [0, 10]; 0 = off.
  double off_plan_m = 0.0;
  double off_plan_velocity_mps = 0.0;
  double stop_speed_mps = 0.3;  ///< Goal reached only below this speed [m/s], (0, 10].
  /// Local goals from a flood of the reachable known free space (inflated HRM, unknown blocked)
  /// within the reach, scored by progress towards the waypoint − goal_offset_weight · distance from
  /// the straight way; the straight-line / lattice search below is the fallback. Default on.
  bool goal_flood = true;
  double goal_offset_weight = 0.3;  ///< [-], [0, 10].
  int flood_max_cells = 600000;     ///< Flood budget [cells], [1000, 1e8].
  /// Keep the committed plan's goal while it is still admissible and a new one would get at most
  /// this much closer to the waypoint (no switching between equally good goals) [m], [0, 10].
  double goal_hysteresis_m = 0.5;
  /// Replan when a new map arrives (at most every min_replan_period_s), so the plan grows with the
  /// known space instead of braking towards its end. [s], [0, 10].
  bool replan_on_map = true;
  double min_replan_period_s = 0.2;
  /// No plan is committed whose path turns more than max_turning_deg within loop_window_m of arc
  /// length (a loop), unless it is a recovery. [deg], [90, 3600]; [m], (0, 100].
  double max_turning_deg = 270.0;
  double loop_window_m = 2.0;
  /// A plan that finished later than its own start time + this (on the planner's clock, see
  /// set_clock) is not committed [s], [0, 1].
  double late_tolerance_s = 0.02;
  bool frontier_points = true;  ///< OccupancyPlanningOptions::frontier_points of the planning map.
  /// Raise the planner's verifier margin (and with it the corridor margin) to at least the HRM
  /// cell's covering radius h·√3/2, so that a verified plan is clear of every occupied CELL even
  /// where the obstacle points are cell centres. Off by default: the mapper sends each occupied
  /// cell's mean return position (surface points, on the surface itself; at a convex edge within
  /// ~h·√2/4 of it), and with h = 0.08 the covering radius would cost 3 cm per side in a gap.
  bool verify_cell_margin = false;

  /// Keys: horizon, replan_distance [m], planning_latency [s], adapt_latency, latency_factor,
  /// max_latency [s], max_plan_age [s], retry_period [s], failure_shrink, min_reach_fraction,
  /// goal_step, goal_search_radius, goal_clearance, min_goal_distance, window_margin, standoff, goal_lattice_step,
  /// retreat [m], retreat_after, approach [m], early_line_up, gap_beyond_wall, gap_before_goal, pass_on_arrival,
  /// arrival_radius [m], arrival_speed [m/s],
  /// pass_early, pass_swing [m], look_through [s], gap_retry_after [s], max_path_stretch, pass_backtrack [m],
  /// no_return [s], hold_through_gaps, hold_past_gap [m], safe_stop, off_plan [m], off_plan_velocity [m/s], stop_speed
  /// [m/s], frontier_points, verify_cell_margin.
  Status load(const ConfigNode& node);
};

enum class RecedingState {
  kIdle,         ///< No mission (or no map yet).
  kFlying,       ///< A committed plan towards the current waypoint exists.
  kFailed,       ///< The last attempt failed (the committed plan, if any, is kept).
  kGoalReached,  ///< The last waypoint was reached at low speed.
};
const char* to_string(RecedingState s);

/// Why a plan was attempted.
/// pass_tube_radius's map: `maps` without the frontier points (unknown space's boundary, at HRM cell
/// centres: DualMap::frontier_at_centres) within `radius` [m] of the axis through `center` along the
/// unit `normal`, from 7 cm to `length` [m] behind `center`, built again from the points kept with
/// `vehicle` and `options`; surface points stay. `cells` (if given) gets the HRM cells of the points
/// left out, sorted. A map without frontier points comes back unchanged.
Expected<map::DualMap> carve_pass_tube(const map::DualMap& maps, const Eigen::Vector3d& center,
                                       const Eigen::Vector3d& normal, double radius, double length,
                                       const VehicleConfig& vehicle, const map::DualMapOptions& options,
                                       std::vector<Eigen::Vector3i>* cells = nullptr);
/// True if the position of `traj` enters one of `cells` (sorted indices of `grid`), sampled every
/// quarter cell at `max_speed_mps`.
bool trajectory_enters_cells(const traj::Trajectory& traj, const map::VoxelGrid& grid,
                             const std::vector<Eigen::Vector3i>& cells, double max_speed_mps);

enum class ReplanTrigger { kNone, kFirst, kUnsafe, kDistance, kAge, kWaypoint, kRetry, kMission, kMap, kOffPlan };
const char* to_string(ReplanTrigger t);

/// What one step() did.
struct RecedingOutcome {
  bool attempted = false;  ///< plan() was called this step.
  bool ok = false;         ///< A new verified plan was committed (publish it).
  ReplanTrigger trigger = ReplanTrigger::kNone;
  std::uint64_t plan_id = 0;  ///< Counter of attempts (ids of published plans increase).
  TimeNs start_time_ns = 0;   ///< tn clock time of t = 0 of `traj`.
  traj::Trajectory traj;      ///< The committed plan (ok only); ends at rest.
  traj::State start, goal;    ///< Boundary states given to the planner.
  std::string reason;         ///< Why it failed (or why nothing was attempted: "no map", ...).
  PlanResult result;          ///< The planner's report (stage times, segment decisions).
  double wall_time_s = 0.0;   ///< Wall time of this step (goal search + plan) [s].
  /// The recovery this attempt belongs to ("" none): "approach" (to a standoff on a gap's axis
  /// after its SE(3) sub-problem failed), "back_off" (retreat after failures at rest), "stop" (a
  /// verified stop replacing an unsafe committed plan, see RecedingOptions::safe_stop), ...
  std::string recovery;
  bool late = false;  ///< Planned fine but finished after its start time: not committed.
};

class RecedingPlanner {
 public:
  /// Checks the options; a mission speed limit later rebuilds the inner Planner.
  static Expected<std::unique_ptr<RecedingPlanner>> create(const VehicleConfig& vehicle, const PlannerOptions& planner,
                                                           const RecedingOptions& options);
  ~RecedingPlanner();

  /// A new mission: waypoint 0 becomes current; the committed plan (if any) is kept until replaced.
  Status set_mission(const Mission& mission);
  /// The planning map from a snapshot (dual_map_from_snapshot with the planner's inflation). Checks
  /// the rest of the committed plan (from `now` on) against the new map; if it became unsafe the next
  /// step() replans at once. Fails (keeping the old map) on an invalid snapshot.
  Status set_map(const map::OccupancySnapshot& snapshot, TimeNs now);
  /// Same with a ready DualMap (from planning_map(), built elsewhere; last_map_build_s() reports its
  /// build_time_s).
  void set_map(map::DualMap maps, TimeNs now);
  /// The map the last set_map replaced (once; nullopt if none or already taken), for a daemon to
  /// reuse its storage for a later map (PlanningMapIngest) instead of allocating a new one.
  std::optional<map::DualMap> take_replaced_map();
  /// The vehicle's latest state estimate (position and velocity are used).
  void set_vehicle_state(const traj::State& state, TimeNs stamp);
  /// Adopts a trajectory as committed (e.g. the last one on tn/trajectory after a restart).
  void set_committed(traj::Trajectory traj, TimeNs start_time_ns, std::uint64_t plan_id);
  /// The clock that step() reads after planning: a plan finished later than its start time
  /// (+ late_tolerance_s) is not committed (the vehicle has flown on along the committed plan; the
  /// new one could diverge from it before it arrives). Null (default): no such check.
  void set_clock(const Clock* clock) { clock_ = clock; }
  /// Feeds back how long (tn clock) the last plan took from step() to publication, for adapt_latency.
  void report_latency(double latency_s);

  /// The trigger step(now) would act on (kNone: nothing to do).
  ReplanTrigger due(TimeNs now) const;
  /// Replans when due(now) says so.
  RecedingOutcome step(TimeNs now);

  /// The local goal on the way from `from` to the current waypoint within `reach_m`, in known free
  /// space; fails when there is no map, no mission or no admissible point.
  Expected<Eigen::Vector3d> local_goal(const Eigen::Vector3d& from, double reach_m) const;
  /// The body sphere at p lies in known free space of the current map (see the header comment).
  bool admissible_goal(const Eigen::Vector3d& p) const;
  /// The admissible point `approach_m` (down to half of it) before the first place of `path` where
  /// the sphere (r + verifier margin) does not fit, straight back along the way through that place,
  /// else walking back along `path`; none if there is no such place or point.
  std::optional<Eigen::Vector3d> approach_point(const std::vector<Eigen::Vector3d>& path) const;
  /// A standoff on the axis of the gap `path` goes through (its narrowest waypoint where the sphere
  /// does not fit): the gap's centre minus d times the wall's normal there (the least-variance
  /// direction of the obstacle points around it on the near side, oriented along the way through),
  /// for the first admissible d of approach_m × {1, 4/3, 2/3, 5/3}: at the gap's height, lined up
  /// with it. None if the points there define no plane across the way or no such point is admissible.
  std::optional<Eigen::Vector3d> approach_on_axis(const std::vector<Eigen::Vector3d>& path) const;
  /// A gap found on `path` (as approach_on_axis finds it): centre, wall normal along the way through,
  /// and the standoff before it.
  struct GapAxis {
    Eigen::Vector3d center, normal, standoff;
  };
  /// How a path (points in flight order, e.g. traj::resample_by_length) runs up to a gap, until
  /// 0.1 m before the wall's plane: how far it swings off the gap's axis beyond the offset it starts
  /// at (pass_swing's measure) and how far it goes back along the axis from the farthest it got
  /// (pass_backtrack's: a wind-up) [m].
  struct AxisDeviation {
    double swing = 0.0, backtrack = 0.0;
  };
  static AxisDeviation axis_deviation(const std::vector<Eigen::Vector3d>& path, const GapAxis& axis);
  std::optional<GapAxis> gap_axis(const std::vector<Eigen::Vector3d>& path) const;
  /// The gap around `near` (a point in the opening, within ~0.1 m of the wall's slab) in a wall of
  /// unit normal `normal` (oriented towards the waypoint): its centre (the centroid of the inflated
  /// high-resolution map's free cells in the slab within 0.7 m) and standoff, as gap_axis.
  std::optional<GapAxis> gap_axis_at(const Eigen::Vector3d& near, const Eigen::Vector3d& normal) const;
  /// Whether map point p is (likely) a frontier point, not a surface seen (see DualMap).
  bool frontier_like(const Eigen::Vector3d& p) const;
  /// Whether an obstacle point lies inside the verifier's level body at p (+ 5 mm + extra_m); `away`
  /// (if not null): the unit direction away from those points (false when they surround p evenly).
  bool body_touches(const Eigen::Vector3d& p, Eigen::Vector3d* away, double extra_m = 0.0) const;
  /// Plans started up to 0.15 m from a rest state whose body touched map points (see step()).
  std::uint64_t start_nudges() const { return nudges_; }
  /// The committed trajectory's state at tn time t (its end state past the end, rest before start).
  std::optional<traj::State> committed_state(TimeNs t) const;

  RecedingState state() const { return state_; }
  bool has_map() const { return maps_.has_value(); }
  bool has_committed() const { return !committed_.empty(); }
  const traj::Trajectory& committed() const { return committed_; }
  TimeNs committed_start_ns() const { return committed_start_ns_; }
  std::uint64_t committed_plan_id() const { return committed_id_; }
  bool committed_unsafe() const { return unsafe_; }
  const std::string& unsafe_reason() const { return unsafe_reason_; }
  std::size_t waypoint_index() const { return waypoint_; }
  const Mission& mission() const { return mission_; }
  double expected_latency_s() const;
  const RecedingOptions& options() const { return opt_; }
  const map::DualMap* maps() const { return maps_ ? &*maps_ : nullptr; }
  double last_map_build_s() const { return map_build_s_; }
  double last_safety_check_s() const { return safety_check_s_; }
  std::uint64_t attempts() const { return attempts_; }
  std::uint64_t successes() const { return successes_; }
  std::uint64_t late_plans() const { return late_; }
  std::uint64_t loops_rejected() const { return loops_rejected_; }
  std::uint64_t off_plan_starts() const { return off_plan_starts_; }  ///< Plans started from the vehicle.
  /// The vehicle is off the committed plan (see RecedingOptions::off_plan_m); false when off.
  bool off_plan() const;
  std::uint64_t recoveries() const { return recoveries_; }

 private:
  RecedingPlanner(const VehicleConfig& vehicle, const PlannerOptions& planner, const RecedingOptions& options);
  void check_committed(TimeNs now);
  void update_waypoint();
  // commit(): install() the outcome's plan as the committed one, plus the bookkeeping of a success
  // (failure streak, reach, counters); install() alone for a recovery stop after a failure.
  void commit(RecedingOutcome& out, TimeNs now);
  void install(RecedingOutcome& out, TimeNs now);
  // The vehicle's state extrapolated to tn time t (position by its velocity; a = j = 0).
  traj::State vehicle_start(TimeNs t) const;
  // The safe_stop fallback: true (and `out` a committed success, recovery "stop") if a verified
  // stop replaced the unsafe committed plan.
  bool try_safe_stop(RecedingOutcome& out, TimeNs now);
  bool committed_finished(TimeNs now) const;
  void update_se3_end();  // committed_se3_end_ns_ from committed_

  VehicleConfig vehicle_;       // as given
  VehicleConfig plan_vehicle_;  // with the mission's speed limit
  PlannerOptions planner_opt_;
  RecedingOptions opt_;
  std::unique_ptr<Planner> planner_;
  Mission mission_;
  bool has_mission_ = false;
  std::size_t waypoint_ = 0;
  bool waypoint_advanced_ = false;
  bool mission_new_ = false;
  std::optional<map::DualMap> maps_;
  std::uint64_t nudges_ = 0;
  std::optional<map::DualMap> replaced_maps_;
  // pass_tube_radius: the unknown space behind a gap pass's gap that its plan through may sweep.
  // attempt_tube_ is the map the current attempt plans in; tube_ the one of the committed plan,
  // carved again from every new map for check_committed.
  struct PassTube {
    GapAxis axis;
    map::DualMap maps;
    std::vector<Eigen::Vector3i> cells;  // the unknown cells carved (HRM indices, sorted)
  };
  std::optional<PassTube> attempt_tube_, tube_;
  Expected<PassTube> carve_tube(const map::DualMap& maps, const GapAxis& axis) const;
  bool centre_in_tube_cells(const traj::Trajectory& traj,
                            const PassTube& tube) const;  // the map before maps_ (see take_replaced_map)
  double map_build_s_ = 0.0, safety_check_s_ = 0.0;
  bool have_state_ = false;
  traj::State vehicle_state_;
  TimeNs vehicle_stamp_ = 0;
  const Clock* clock_ = nullptr;
  std::unique_ptr<internal::FloodGoalSearch> flood_;
  bool map_new_ = false;  // a map arrived since the last attempt
  TimeNs last_attempt_ns_ = 0;
  std::string recovery_;                                        // the recovery the next attempt belongs to
  Eigen::Vector3d planning_start_v_ = Eigen::Vector3d::Zero();  // velocity of the attempt's start state
  traj::Trajectory committed_;
  TimeNs committed_start_ns_ = 0;
  TimeNs committed_se3_end_ns_ = 0;  // tn time the committed plan is past its last narrow place (0: none)
  std::uint64_t committed_id_ = 0;
  Eigen::Vector3d committed_goal_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_plan_from_ = Eigen::Vector3d::Zero();  // vehicle position when the last plan started
  TimeNs last_plan_ns_ = 0;
  bool unsafe_ = false;
  std::string unsafe_reason_;
  bool failed_ = false;
  TimeNs last_failure_ns_ = 0;
  double reach_scale_ = 1.0;
  int fail_streak_ = 0;
  std::optional<Eigen::Vector3d> approach_;  // next local goal: lined up before a narrow place
  // How much farther from the waypoint than the start the known free way to the last local goal
  // went [m] (set by local_goal): a plan that moves away by more than 0.5 m on such a way is a
  // detour the map demands, reported as the recovery "detour".
  mutable double goal_retreat_m_ = 0.0;
  // The gap-pass recovery: after a narrow place's SE(3) sub-problem failed, go to the standoff on its
  // axis (stage 0), look through it until the space behind on the axis is known (stage 1), then plan
  // straight through to a point on the axis behind it.
  struct GapPass {
    GapAxis axis;
    int stage = 0;
    int tries = 0;
    TimeNs stage_since = 0;
    int early_tries = 0;    // pass_early attempts from the way to the standoff
    TimeNs early_at = 0;    // the last one
    int commits = 0;        // plans through committed (each then turned unsafe, or it would be through)
    int shape_rejects = 0;  // plans through not committed for pass_swing / pass_backtrack (not early)
  };
  std::optional<GapPass> gap_pass_;
  // The gap local_goal lined up with past a blocking wall (gap_beyond_wall), for step() to commit to
  // as a gap pass; and the gaps whose pass was given up (not lined up with again).
  mutable std::optional<GapAxis> beyond_gap_;
  struct GivenUpGap {
    Eigen::Vector3d center;
    TimeNs since = 0;
  };
  std::vector<GivenUpGap> given_up_gaps_;
  struct PassedGap {
    GapAxis axis;
    TimeNs since = 0;
  };
  std::optional<PassedGap> passed_gap_;  // the last gap a gap pass went through, and when
  // The explore recovery: no known free space makes progress (a wall whose way through is not seen):
  // viewpoints that widen the view of it — back off, then along it either way, then further back.
  struct Explore {
    Eigen::Vector3d from, normal, along;
    int next = 0;
  };
  std::optional<Explore> explore_;
  bool last_failure_no_goal_ = false;
  // Where the vehicle stood when no known free space made progress (dead ends): local goals keep
  // 1.8 m away from them, so the flood leads elsewhere along the obstacle (exploring it)
  // instead of back to the same spot; forgotten once the vehicle got past them.
  std::vector<Eigen::Vector3d> dead_ends_;
  bool near_dead_end(const Eigen::Vector3d& p) const;
  std::optional<Eigen::Vector3d> explore_goal();
  // The next explore viewpoint around `from` (a new cycle when the vehicle is elsewhere, or the
  // cycle is used up); counts a recovery. None only when no viewpoint at all is admissible.
  std::optional<Eigen::Vector3d> next_viewpoint(const Eigen::Vector3d& from);
  // The recovery viewpoint the committed plan flies to (explore, back_off), kept through routine
  // replans until reached or a way on is known (see step()).
  struct PendingView {
    Eigen::Vector3d goal;
    std::string kind;
    double stuck_to_go_m = 0.0;  // distance to the waypoint where the vehicle was stuck [m]
    std::size_t waypoint = 0;
  };
  std::optional<PendingView> view_;
  // Where the vehicle was when retreat_after failures in a row at rest triggered a recovery.
  std::vector<Eigen::Vector3d> stuck_at_;
  double latency_ema_s_ = -1.0;
  std::uint64_t attempts_ = 0, successes_ = 0, late_ = 0, loops_rejected_ = 0, recoveries_ = 0;
  std::uint64_t off_plan_starts_ = 0;
  RecedingState state_ = RecedingState::kIdle;
};

/// The planning map RecedingPlanner::set_map(snapshot, now) builds (dual_map_from_snapshot with the
/// planner's resolutions and inflation, frontier points as configured). A free function touching no
/// planner state, so a daemon can build maps on its own thread and hand them to set_map(DualMap).
Expected<map::DualMap> planning_map(const map::OccupancySnapshot& snapshot, const VehicleConfig& vehicle,
                                    const PlannerOptions& planner, const RecedingOptions& options);
/// The options planning_map() builds with.
map::OccupancyPlanningOptions planning_map_options(const PlannerOptions& planner, const RecedingOptions& options);

/// planning_map() for a stream of snapshots (tn/map at 10 Hz), kept up to date incrementally by a
/// map::PlanningMapBuilder: each ingest gives exactly planning_map() of that snapshot, at the cost
/// of what changed since the previous one. For a daemon's map thread (one per stream; not
/// thread-safe). Allocation-free in the steady state when `out` is a recycled map of the same
/// window (RecedingPlanner::take_replaced_map).
class PlanningMapIngest {
 public:
  static Expected<PlanningMapIngest> create(const PlannerOptions& planner, const RecedingOptions& options);

  /// Brings the map up to date with `snapshot` and copies it into `out` (reusing out's storage).
  /// out.build_time_s = the update plus the copy [s]. An invalid snapshot (sizes that do not match
  /// its dims, a resolution other than the planner's, ...) is refused with its error and counted in
  /// rejected(); `out` is then untouched and the next valid snapshot is ingested as usual.
  Status ingest(const map::OccupancySnapshot& snapshot, map::DualMap& out);

  std::uint64_t ingested() const { return ingested_; }  ///< Snapshots turned into maps.
  std::uint64_t rejected() const { return rejected_; }  ///< Snapshots refused.
  /// What the last successful update did (full build or incremental, points changed, time).
  const map::PlanningMapBuilder::UpdateStats& last_update() const { return builder_.last_update(); }

 private:
  explicit PlanningMapIngest(map::PlanningMapBuilder b) : builder_(std::move(b)) {}
  map::PlanningMapBuilder builder_;
  std::uint64_t ingested_ = 0, rejected_ = 0;
};

/// The part of `traj` from global time t0 on, re-parameterised to start at 0 (coefficients shifted
/// exactly; the piece containing t0 is cut). Empty when t0 ≥ duration.
traj::Trajectory trajectory_tail(const traj::Trajectory& traj, double t0);

}  // namespace tn::planner

#include "tn/planner/receding.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <utility>

#include "goal_search.hpp"
#include "tn/core/log.hpp"
#include "tn/map/pcd.hpp"
#include "tn/trajectory/lqmt.hpp"
#include "tn/trajectory/path_metrics.hpp"
#include "tn/verify/verify.hpp"

namespace tn::planner {

// ---------------------------------------------------------------------------------------------
// Mission

Status Mission::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(node.get("name", name));
  if (node.has("id")) {
    double id_d = static_cast<double>(id);
    TN_RETURN_IF_ERROR(node.get("id", id_d, Range::Closed(0, 9007199254740992.0), ""));
    if (id_d != std::floor(id_d)) return InvalidArgument(node.where("id"), ": id must be a whole number");
    id = static_cast<std::uint64_t>(id_d);
  }
  if (node.has("speed_limit"))
    TN_RETURN_IF_ERROR(node.get("speed_limit", speed_limit_mps, Range::OpenClosed(0, 30), "m/s"));
  TN_RETURN_IF_ERROR(node.get("waypoint_radius", waypoint_radius_m, Range::OpenClosed(0, 10), "m"));
  TN_RETURN_IF_ERROR(node.get("goal_radius", goal_radius_m, Range::OpenClosed(0, 10), "m"));
  if (!node.has("waypoints")) return InvalidArgument(node.where(), ": waypoints is missing (at least one is needed)");
  auto seq = node.sequence("waypoints");
  if (!seq) return seq.status();
  if (seq->empty()) return InvalidArgument(node.where("waypoints"), ": waypoints is empty (at least one is needed)");
  waypoints.clear();
  for (const ConfigNode& w : *seq) {
    if (!w.has("p"))
      return InvalidArgument(w.where(), ": ", w.prefix(), ".p is missing (write - {p: [x, y, z]} in metres, ENU)");
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    TN_RETURN_IF_ERROR(w.get("p", p, Range::Closed(-1e6, 1e6), "m"));
    waypoints.push_back(p);
  }
  return Status::Ok();
}

Status Mission::validate(const std::string& where) const {
  if (waypoints.empty()) return InvalidArgument(where, ": waypoints is empty (at least one is needed)");
  for (std::size_t i = 0; i < waypoints.size(); ++i)
    if (!waypoints[i].allFinite() || waypoints[i].cwiseAbs().maxCoeff() > 1e6)
      return InvalidArgument(where, ": waypoints[", i, "] = (", waypoints[i].transpose(),
                             ") is not finite or beyond 1e6 m");
  if (!(speed_limit_mps >= 0 && speed_limit_mps <= 30))
    return InvalidArgument(where, ": speed_limit = ", speed_limit_mps, " is outside (0, 30] m/s");
  if (!(waypoint_radius_m > 0 && waypoint_radius_m <= 10))
    return InvalidArgument(where, ": waypoint_radius = ", waypoint_radius_m, " is outside (0, 10] m");
  if (!(goal_radius_m > 0 && goal_radius_m <= 10))
    return InvalidArgument(where, ": goal_radius = ", goal_radius_m, " is outside (0, 10] m");
  return Status::Ok();
}

namespace {
Expected<Mission> mission_from(Expected<ConfigNode> root) {
  if (!root) return root.status();
  Mission m;
  TN_RETURN_IF_ERROR(m.load(*root));
  TN_RETURN_IF_ERROR(root->finish());
  TN_RETURN_IF_ERROR(m.validate(root->file()));
  return m;
}
}  // namespace

Expected<Mission> load_mission(const std::string& path) { return mission_from(ConfigNode::load_file(path)); }

Expected<Mission> parse_mission(const std::string& yaml, const std::string& name) {
  return mission_from(ConfigNode::parse(yaml, name));
}

// ---------------------------------------------------------------------------------------------
// Options

Status RecedingOptions::load(const ConfigNode& n) {
  TN_RETURN_IF_ERROR(n.get("horizon", horizon_m, Range::OpenClosed(0, 100), "m"));
  TN_RETURN_IF_ERROR(n.get("replan_distance", replan_distance_m, Range::OpenClosed(0, 100), "m"));
  TN_RETURN_IF_ERROR(n.get("planning_latency", planning_latency_s, Range::Closed(0, 5), "s"));
  TN_RETURN_IF_ERROR(n.get("adapt_latency", adapt_latency));
  TN_RETURN_IF_ERROR(n.get("latency_factor", latency_factor, Range::Closed(1, 10), ""));
  TN_RETURN_IF_ERROR(n.get("max_latency", max_latency_s, Range::Closed(0, 5), "s"));
  TN_RETURN_IF_ERROR(n.get("max_plan_age", max_plan_age_s, Range::Closed(0, 60), "s"));
  TN_RETURN_IF_ERROR(n.get("retry_period", retry_period_s, Range::Closed(0, 10), "s"));
  TN_RETURN_IF_ERROR(n.get("failure_shrink", failure_shrink, Range::OpenClosed(0, 1), ""));
  TN_RETURN_IF_ERROR(n.get("min_reach_fraction", min_reach_fraction, Range::OpenClosed(0, 1), ""));
  TN_RETURN_IF_ERROR(n.get("goal_step", goal_step_m, Range::Closed(0.01, 2), "m"));
  TN_RETURN_IF_ERROR(n.get("goal_search_radius", goal_search_radius_m, Range::Closed(0, 5), "m"));
  TN_RETURN_IF_ERROR(n.get("goal_clearance", goal_clearance_m, Range::Closed(0, 2), "m"));
  TN_RETURN_IF_ERROR(n.get("min_goal_distance", min_goal_distance_m, Range::Closed(0, 10), "m"));
  TN_RETURN_IF_ERROR(n.get("window_margin", window_margin_m, Range::Closed(0, 5), "m"));
  TN_RETURN_IF_ERROR(n.get("standoff", standoff_m, Range::Closed(0, 10), "m"));
  TN_RETURN_IF_ERROR(n.get("goal_lattice_step", goal_lattice_step_m, Range::Closed(0, 2), "m"));
  TN_RETURN_IF_ERROR(n.get("retreat_after", retreat_after, Range::Closed(0, 1000), ""));
  TN_RETURN_IF_ERROR(n.get("retreat", retreat_m, Range::Closed(0, 10), "m"));
  TN_RETURN_IF_ERROR(n.get("approach", approach_m, Range::Closed(0, 10), "m"));
  TN_RETURN_IF_ERROR(n.get("early_line_up", early_line_up));
  TN_RETURN_IF_ERROR(n.get("gap_beyond_wall", gap_beyond_wall));
  TN_RETURN_IF_ERROR(n.get("gap_before_goal", gap_before_goal));
  TN_RETURN_IF_ERROR(n.get("pass_on_arrival", pass_on_arrival));
  TN_RETURN_IF_ERROR(n.get("arrival_radius", arrival_radius_m, Range::OpenClosed(0, 2), "m"));
  TN_RETURN_IF_ERROR(n.get("arrival_speed", arrival_speed_mps, Range::OpenClosed(0, 5), "m/s"));
  TN_RETURN_IF_ERROR(n.get("pass_early", pass_early));
  TN_RETURN_IF_ERROR(n.get("pass_swing", pass_swing_m, Range::Closed(0, 10), "m"));
  TN_RETURN_IF_ERROR(n.get("pass_backtrack", pass_backtrack_m, Range::Closed(0, 10), "m"));
  TN_RETURN_IF_ERROR(n.get("pass_tube_radius", pass_tube_radius_m, Range::Closed(0, 2), "m"));
  TN_RETURN_IF_ERROR(n.get("pass_tube_length", pass_tube_length_m, Range::Closed(0, 5), "m"));
  TN_RETURN_IF_ERROR(n.get("unsafe_tolerance", unsafe_tolerance_m, Range::Closed(0, 0.1), "m"));
  TN_RETURN_IF_ERROR(n.get("no_return", no_return_s, Range::Closed(0, 60), "s"));
  TN_RETURN_IF_ERROR(n.get("look_through", look_through_s, Range::Closed(0, 60), "s"));
  TN_RETURN_IF_ERROR(n.get("gap_retry_after", gap_retry_after_s, Range::Closed(0, 600), "s"));
  TN_RETURN_IF_ERROR(n.get("max_path_stretch", max_path_stretch, Range::Closed(0, 100), ""));
  if (max_path_stretch != 0 && max_path_stretch < 1)
    return Error(ErrorCode::kInvalidArgument, "max_path_stretch = ", max_path_stretch, " must be 0 (off) or >= 1");
  TN_RETURN_IF_ERROR(n.get("hold_through_gaps", hold_through_gaps));
  TN_RETURN_IF_ERROR(n.get("hold_past_gap", hold_past_gap_m, Range::Closed(0, 10), "m"));
  TN_RETURN_IF_ERROR(n.get("safe_stop", safe_stop));
  TN_RETURN_IF_ERROR(n.get("off_plan", off_plan_m, Range::Closed(0, 10), "m"));
  TN_RETURN_IF_ERROR(n.get("off_plan_velocity", off_plan_velocity_mps, Range::Closed(0, 10), "m/s"));
  TN_RETURN_IF_ERROR(n.get("stop_speed", stop_speed_mps, Range::OpenClosed(0, 10), "m/s"));
  TN_RETURN_IF_ERROR(n.get("frontier_points", frontier_points));
  TN_RETURN_IF_ERROR(n.get("verify_cell_margin", verify_cell_margin));
  TN_RETURN_IF_ERROR(n.get("goal_flood", goal_flood));
  TN_RETURN_IF_ERROR(n.get("goal_offset_weight", goal_offset_weight, Range::Closed(0, 10), ""));
  TN_RETURN_IF_ERROR(n.get("flood_max_cells", flood_max_cells, Range::Closed(1000, 1e8), "cells"));
  TN_RETURN_IF_ERROR(n.get("goal_hysteresis", goal_hysteresis_m, Range::Closed(0, 10), "m"));
  TN_RETURN_IF_ERROR(n.get("replan_on_map", replan_on_map));
  TN_RETURN_IF_ERROR(n.get("min_replan_period", min_replan_period_s, Range::Closed(0, 10), "s"));
  TN_RETURN_IF_ERROR(n.get("max_turning", max_turning_deg, Range::Closed(90, 3600), "deg"));
  TN_RETURN_IF_ERROR(n.get("loop_window", loop_window_m, Range::OpenClosed(0, 100), "m"));
  TN_RETURN_IF_ERROR(n.get("late_tolerance", late_tolerance_s, Range::Closed(0, 1), "s"));
  if (max_latency_s < planning_latency_s)
    return InvalidArgument(n.where("max_latency"), ": max_latency = ", max_latency_s,
                           " s is below planning_latency = ", planning_latency_s, " s");
  return Status::Ok();
}

const char* to_string(RecedingState s) {
  switch (s) {
    case RecedingState::kIdle:
      return "idle";
    case RecedingState::kFlying:
      return "flying";
    case RecedingState::kFailed:
      return "failed";
    case RecedingState::kGoalReached:
      return "goal_reached";
  }
  return "?";
}

const char* to_string(ReplanTrigger t) {
  switch (t) {
    case ReplanTrigger::kNone:
      return "none";
    case ReplanTrigger::kFirst:
      return "first";
    case ReplanTrigger::kUnsafe:
      return "unsafe";
    case ReplanTrigger::kDistance:
      return "distance";
    case ReplanTrigger::kAge:
      return "age";
    case ReplanTrigger::kWaypoint:
      return "waypoint";
    case ReplanTrigger::kRetry:
      return "retry";
    case ReplanTrigger::kMission:
      return "mission";
    case ReplanTrigger::kMap:
      return "map";
    case ReplanTrigger::kOffPlan:
      return "off_plan";
  }
  return "?";
}

// ---------------------------------------------------------------------------------------------
// Trajectory tail

namespace {
// Coefficients of q(τ) = p(τ + t0): q_m = Σ_{k ≥ m} c_k · C(k, m) · t0^(k − m).
traj::Coeffs shift_coeffs(const traj::Coeffs& c, double t0) {
  traj::Coeffs q = traj::Coeffs::Zero();
  double binom[traj::kNumCoeffs][traj::kNumCoeffs] = {};
  for (int k = 0; k < traj::kNumCoeffs; ++k) {
    binom[k][0] = 1.0;
    for (int m = 1; m <= k; ++m) binom[k][m] = binom[k - 1][m - 1] + (m <= k - 1 ? binom[k - 1][m] : 0.0);
  }
  double pw[traj::kNumCoeffs];
  pw[0] = 1.0;
  for (int i = 1; i < traj::kNumCoeffs; ++i) pw[i] = pw[i - 1] * t0;
  for (int m = 0; m < traj::kNumCoeffs; ++m)
    for (int k = m; k < traj::kNumCoeffs; ++k) q.col(m) += c.col(k) * (binom[k][m] * pw[k - m]);
  return q;
}
}  // namespace

traj::Trajectory trajectory_tail(const traj::Trajectory& traj, double t0) {
  constexpr double kMinPiece = 1e-6;  // [s] shorter remainders are dropped (the verifier wants > 0)
  traj::Trajectory out;
  if (traj.empty() || !(t0 < traj.duration() - kMinPiece)) return out;
  double t = std::max(0.0, t0);
  for (const traj::Piece& p : traj.pieces()) {
    if (t >= p.duration - kMinPiece) {
      t -= p.duration;
      if (t < 0) t = 0;
      continue;
    }
    if (t > 0) {
      traj::Piece cut = p;
      cut.coeffs = shift_coeffs(p.coeffs, t);
      cut.duration = p.duration - t;
      out.append(cut);
      t = 0;
    } else {
      out.append(p);
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Failure dumps (debugging aid: $TN_RECEDING_DUMP=DIR writes every failed attempt's planning map
// points as DIR/plan_<id>.pcd and its query as DIR/plan_<id>.yaml, for `tn plan` offline; with
// $TN_RECEDING_DUMP_ALL=1 every committed attempt's too).

namespace {
void dump_failure(const map::DualMap& maps, const traj::State& start, const Eigen::Vector3d& goal,
                  std::uint64_t plan_id, const std::string& reason) {
  const char* dir = std::getenv("TN_RECEDING_DUMP");
  if (dir == nullptr || *dir == '\0') return;
  const std::string stem = str(dir, "/plan_", plan_id);
  if (auto s = map::save_pcd(stem + ".pcd", maps.points.points()); !s.ok()) {
    log::warn("receding: dump: ", s.message());
    return;
  }
  std::ofstream y(stem + ".yaml");
  auto v3 = [](const Eigen::Vector3d& v) { return str("[", v.x(), ", ", v.y(), ", ", v.z(), "]"); };
  y.precision(17);
  y << "# tn plan --map plan_" << plan_id << ".pcd --config <planner.yaml + these bounds>\n"
    << "bounds: {min: " << v3(maps.bounds.min) << ", max: " << v3(maps.bounds.max) << "}\n"
    << "start: {p: " << v3(start.p) << ", v: " << v3(start.v) << ", a: " << v3(start.a) << ", j: " << v3(start.j)
    << "}\n"
    << "goal: " << v3(goal) << "\n"
    << "reason: \"" << reason.substr(0, 300) << "\"\n";
}
}  // namespace

// ---------------------------------------------------------------------------------------------
// RecedingPlanner

RecedingPlanner::RecedingPlanner(const VehicleConfig& vehicle, const PlannerOptions& planner,
                                 const RecedingOptions& options)
    : vehicle_(vehicle),
      plan_vehicle_(vehicle),
      planner_opt_(planner),
      opt_(options),
      flood_(std::make_unique<internal::FloodGoalSearch>()) {
  if (opt_.verify_cell_margin) {
    const double h = planner_opt_.map.hrm_resolution_m > 0 ? planner_opt_.map.hrm_resolution_m : vehicle.half_height_m;
    planner_opt_.verify.safety_margin_m =
        std::max(planner_opt_.verify.safety_margin_m, map::snapshot_covering_radius(h));
  }
  planner_ = std::make_unique<Planner>(plan_vehicle_, planner_opt_);
}

RecedingPlanner::~RecedingPlanner() = default;

Expected<std::unique_ptr<RecedingPlanner>> RecedingPlanner::create(const VehicleConfig& vehicle,
                                                                   const PlannerOptions& planner,
                                                                   const RecedingOptions& options) {
  TN_RETURN_IF_ERROR(vehicle.validate());
  if (!(options.horizon_m > 0) || !(options.replan_distance_m > 0) || !(options.goal_step_m > 0) ||
      !(options.failure_shrink > 0 && options.failure_shrink <= 1) || !(options.min_reach_fraction > 0) ||
      options.planning_latency_s < 0 || options.max_latency_s < options.planning_latency_s ||
      options.latency_factor < 1)
    return InvalidArgument(
        "receding planner options: horizon, replan_distance, goal_step must be > 0, "
        "failure_shrink and min_reach_fraction in (0, 1], 0 <= planning_latency <= max_latency, "
        "latency_factor >= 1");
  return std::unique_ptr<RecedingPlanner>(new RecedingPlanner(vehicle, planner, options));
}

Status RecedingPlanner::set_mission(const Mission& mission) {
  TN_RETURN_IF_ERROR(mission.validate(mission.name.empty() ? "mission" : "mission '" + mission.name + "'"));
  const double v_max =
      mission.speed_limit_mps > 0 ? std::min(vehicle_.v_max_mps, mission.speed_limit_mps) : vehicle_.v_max_mps;
  if (v_max != plan_vehicle_.v_max_mps) {
    plan_vehicle_.v_max_mps = v_max;
    planner_ = std::make_unique<Planner>(plan_vehicle_, planner_opt_);
  }
  mission_ = mission;
  has_mission_ = true;
  waypoint_ = 0;
  waypoint_advanced_ = false;
  mission_new_ = true;
  failed_ = false;
  reach_scale_ = 1.0;
  state_ = RecedingState::kIdle;
  view_.reset();
  if (have_state_) update_waypoint();
  return Status::Ok();
}

map::OccupancyPlanningOptions planning_map_options(const PlannerOptions& planner, const RecedingOptions& options) {
  map::OccupancyPlanningOptions po;
  po.dual = planner.map;
  po.frontier_points = options.frontier_points;
  return po;
}

Expected<map::DualMap> planning_map(const map::OccupancySnapshot& snapshot, const VehicleConfig& vehicle,
                                    const PlannerOptions& planner, const RecedingOptions& options) {
  return map::dual_map_from_snapshot(snapshot, vehicle, planning_map_options(planner, options));
}

Expected<PlanningMapIngest> PlanningMapIngest::create(const PlannerOptions& planner, const RecedingOptions& options) {
  auto b = map::PlanningMapBuilder::create(planning_map_options(planner, options));
  if (!b) return b.status();
  return PlanningMapIngest(std::move(*b));
}

Status PlanningMapIngest::ingest(const map::OccupancySnapshot& snapshot, map::DualMap& out) {
  const Stopwatch sw;
  if (Status s = builder_.update(snapshot); !s.ok()) {
    ++rejected_;
    return s;
  }
  out = builder_.map();  // copy-assignment: the vectors keep their capacity
  out.build_time_s = sw.elapsed_s();
  ++ingested_;
  return Status::Ok();
}

Status RecedingPlanner::set_map(const map::OccupancySnapshot& snapshot, TimeNs now) {
  auto m = planning_map(snapshot, plan_vehicle_, planner_opt_, opt_);
  if (!m) return m.status();
  set_map(std::move(*m), now);
  return Status::Ok();
}

void RecedingPlanner::set_map(map::DualMap maps, TimeNs now) {
  map_build_s_ = maps.build_time_s;
  if (maps_) replaced_maps_ = std::move(maps_);
  maps_ = std::move(maps);
  map_new_ = true;
  if (tube_) {
    // The committed plan through a pass tube is checked in the new map carved along the same tube,
    // until the vehicle is past the tube's end.
    const double behind = have_state_ ? (vehicle_state_.p - tube_->axis.center).dot(tube_->axis.normal) : 0.0;
    Expected<PassTube> t = Error(ErrorCode::kFailed, "past the tube");
    if (behind <= opt_.pass_tube_length_m + 0.3) t = carve_tube(*maps_, tube_->axis);
    if (t)
      tube_ = std::move(*t);
    else
      tube_.reset();
  }
  check_committed(now);
}

std::optional<map::DualMap> RecedingPlanner::take_replaced_map() {
  std::optional<map::DualMap> m = std::move(replaced_maps_);
  replaced_maps_.reset();
  return m;
}

void RecedingPlanner::check_committed(TimeNs now) {
  safety_check_s_ = 0.0;
  if (committed_.empty() || !maps_) return;
  const Stopwatch sw;
  const double t0 = ns_to_s(now - committed_start_ns_);
  const traj::Trajectory tail = trajectory_tail(committed_, t0);
  const map::PointIndex& points = tube_ ? tube_->maps.points : maps_->points;
  verify::VerifierOptions vo = planner_opt_.verify;
  vo.check_limits = false;  // verified at planning time; only the geometry can change with the map
  vo.safety_margin_m = std::max(0.0, vo.safety_margin_m - opt_.unsafe_tolerance_m);
  vo.stop_at_first_violation = true;
  if (tail.empty()) {
    // Finished: the vehicle rests at the end point; is that still clear?
    const Eigen::Vector3d end = committed_.position(committed_.duration());
    if (points.any_within(end, plan_vehicle_.radius_m + vo.safety_margin_m)) {
      unsafe_ = true;
      unsafe_reason_ = str("the committed plan's end point (", end.transpose(), ") is no longer clear");
    }
  } else {
    const verify::VerifyReport rep = verify::verify(tail, points, plan_vehicle_, vo);
    if (!rep.ok) {
      unsafe_ = true;
      unsafe_reason_ = str("committed plan ", committed_id_, " unsafe in the new map: ", rep.summary());
    }
  }
  safety_check_s_ = sw.elapsed_s();
}

void RecedingPlanner::set_vehicle_state(const traj::State& state, TimeNs stamp) {
  vehicle_state_ = state;
  vehicle_stamp_ = stamp;
  have_state_ = true;
  update_waypoint();
}

void RecedingPlanner::set_committed(traj::Trajectory traj, TimeNs start_time_ns, std::uint64_t plan_id) {
  committed_ = std::move(traj);
  tube_.reset();
  committed_start_ns_ = start_time_ns;
  update_se3_end();  // an adopted plan through a gap is held through it like one of ours
  committed_id_ = plan_id;
  attempts_ = std::max(attempts_, plan_id);
  committed_goal_ = committed_.empty() ? Eigen::Vector3d::Zero() : committed_.position(committed_.duration());
  unsafe_ = false;
  unsafe_reason_.clear();
}

void RecedingPlanner::report_latency(double latency_s) {
  if (!std::isfinite(latency_s) || latency_s < 0) return;
  latency_ema_s_ = latency_ema_s_ < 0 ? latency_s : 0.8 * latency_ema_s_ + 0.2 * latency_s;
}

double RecedingPlanner::expected_latency_s() const {
  if (!opt_.adapt_latency || latency_ema_s_ < 0) return opt_.planning_latency_s;
  return std::clamp(opt_.latency_factor * latency_ema_s_, opt_.planning_latency_s, opt_.max_latency_s);
}

void RecedingPlanner::update_waypoint() {
  if (!has_mission_ || !have_state_) return;
  const bool last = waypoint_ + 1 >= mission_.waypoints.size();
  const double d = (vehicle_state_.p - mission_.waypoints[waypoint_]).norm();
  if (!last && d < mission_.waypoint_radius_m) {
    ++waypoint_;
    waypoint_advanced_ = true;
    log::info("receding: waypoint ", waypoint_ - 1, " passed; heading for waypoint ", waypoint_, " (",
              mission_.waypoints[waypoint_].transpose(), ")");
  } else if (last && d < mission_.goal_radius_m && vehicle_state_.v.norm() < opt_.stop_speed_mps) {
    state_ = RecedingState::kGoalReached;
  }
}

bool RecedingPlanner::near_dead_end(const Eigen::Vector3d& p) const {
  for (const auto& d : dead_ends_)
    if ((p - d).norm() < 1.8) return true;
  return false;
}

std::optional<Eigen::Vector3d> RecedingPlanner::next_viewpoint(const Eigen::Vector3d& from) {
  // A new cycle of viewpoints when there is none yet or the vehicle is elsewhere than where the
  // last one started (the views are relative to where it is stuck).
  for (int pass = 0; pass < 2; ++pass) {
    if (!explore_ || (explore_->from - from).norm() > 1.5 || pass == 1) {
      Explore e;
      e.from = from;
      Eigen::Vector3d to_wp = mission_.waypoints[waypoint_] - from;
      to_wp.z() = 0;  // back / along are horizontal; up is up
      e.normal = to_wp.norm() > 1e-6 ? Eigen::Vector3d(to_wp.normalized()) : Eigen::Vector3d::UnitX();
      e.along = Eigen::Vector3d::UnitZ().cross(e.normal).normalized();
      explore_ = e;
    }
    if (auto g = explore_goal()) {
      ++recoveries_;
      return g;
    }
  }
  explore_.reset();
  // Boxed in (a corner, the map window): forget the dead ends, so the local goals they excluded
  // move the vehicle on and it gets stuck, if at all, somewhere with room for the views.
  if (!dead_ends_.empty()) {
    log::info("receding: no explore viewpoint is admissible around (", from.transpose(), "): forgetting ",
              dead_ends_.size(), " dead end(s)");
    dead_ends_.clear();
  }
  return std::nullopt;
}

std::optional<Eigen::Vector3d> RecedingPlanner::explore_goal() {
  if (!explore_) return std::nullopt;
  Explore& e = *explore_;
  // Viewpoints that change what the LiDAR sees of what blocks the way, in this order: back and
  // down, back (a wider view), along it either way (a gap far aside shows at a shallower angle),
  // back and up, beside and below (where there is no room behind), then farther. Height matters: the sensor's vertical
  // field of view is narrow on one side (the Mid-360's −7°…52°), so close to a wall a gap below the vehicle is out of
  // view whatever it does at that height. Offsets [m]: back (away from the waypoint, horizontally), side, up.
  struct View {
    double back, side, up;
  };
  static constexpr View kViews[] = {
      {1.5, 0.0, -0.7}, {2.0, 0.0, 0.0},   {1.5, 2.5, 0.0},   {1.5, -2.5, 0.0},  {1.5, 0.0, 0.7},  {0.0, 2.5, 0.0},
      {0.0, -2.5, 0.0}, {0.0, 0.0, -0.8},  {0.3, 1.2, -0.6},  {0.3, -1.2, -0.6}, {2.5, 0.0, -0.7}, {1.0, 4.0, 0.0},
      {1.0, -4.0, 0.0}, {2.0, 1.5, -0.7},  {2.0, -1.5, -0.7}, {2.0, 1.5, 0.7},   {2.0, -1.5, 0.7}, {3.0, 0.0, 0.0},
      {3.0, 2.5, -0.5}, {3.0, -2.5, -0.5}, {-0.3, 2.0, 0.5},  {-0.3, -2.0, 0.5}};
  constexpr int kViewCount = static_cast<int>(sizeof(kViews) / sizeof(kViews[0]));
  while (e.next < kViewCount) {
    const View& v = kViews[e.next++];
    const Eigen::Vector3d c = e.from - v.back * e.normal + v.side * e.along + v.up * Eigen::Vector3d::UnitZ();
    // The farthest admissible point on the way there, at least 0.5 m from where the vehicle stands
    // (an obstacle, the floor or the map window cut the way short), else one within 0.45 m of the
    // viewpoint.
    const Eigen::Vector3d d = c - e.from;
    const double len = d.norm();
    for (double t = len; t >= 0.5; t -= opt_.goal_step_m) {
      const Eigen::Vector3d q = e.from + (t / len) * d;
      if (admissible_goal(q)) return q;
    }
    for (double rho = 0.15; rho <= 0.45 + 1e-9; rho += 0.15)
      for (const Eigen::Vector3d& dir :
           {e.normal, Eigen::Vector3d(-e.normal), e.along, Eigen::Vector3d(-e.along),
            Eigen::Vector3d(Eigen::Vector3d::UnitZ()), Eigen::Vector3d(-Eigen::Vector3d::UnitZ())})
        if (admissible_goal(c + rho * dir)) return Eigen::Vector3d(c + rho * dir);
  }
  return std::nullopt;
}

bool RecedingPlanner::off_plan() const {
  if (committed_.empty() || !have_state_ || !(opt_.off_plan_m > 0 || opt_.off_plan_velocity_mps > 0)) return false;
  const traj::State on = *committed_state(vehicle_stamp_);
  return (opt_.off_plan_m > 0 && (vehicle_state_.p - on.p).norm() > opt_.off_plan_m) ||
         (opt_.off_plan_velocity_mps > 0 && (vehicle_state_.v - on.v).norm() > opt_.off_plan_velocity_mps);
}

bool RecedingPlanner::committed_finished(TimeNs now) const {
  return committed_.empty() || ns_to_s(now - committed_start_ns_) >= committed_.duration();
}

std::optional<traj::State> RecedingPlanner::committed_state(TimeNs t) const {
  if (committed_.empty()) return std::nullopt;
  return committed_.state(ns_to_s(t - committed_start_ns_));
}

ReplanTrigger RecedingPlanner::due(TimeNs now) const {
  if (!has_mission_ || !maps_) return ReplanTrigger::kNone;
  if (state_ == RecedingState::kGoalReached && !mission_new_) return ReplanTrigger::kNone;
  if (committed_.empty() && !have_state_) return ReplanTrigger::kNone;  // first plan needs odometry
  if (failed_ && ns_to_s(now - last_failure_ns_) < opt_.retry_period_s) return ReplanTrigger::kNone;
  if (committed_.empty()) return failed_ ? ReplanTrigger::kRetry : ReplanTrigger::kFirst;
  if (mission_new_) return ReplanTrigger::kMission;
  if (unsafe_) return ReplanTrigger::kUnsafe;
  if (off_plan() && ns_to_s(now - last_attempt_ns_) >= opt_.min_replan_period_s) return ReplanTrigger::kOffPlan;
  if (waypoint_advanced_) return ReplanTrigger::kWaypoint;
  if (failed_) return ReplanTrigger::kRetry;
  // A committed plan that already ends at the current waypoint (within the radius that counts it as
  // reached: the local goal is the admissible point nearest it) needs no refresh while it is safe.
  const bool last = waypoint_ + 1 == mission_.waypoints.size();
  const double reach = last ? mission_.goal_radius_m : mission_.waypoint_radius_m;
  if ((committed_goal_ - mission_.waypoints[waypoint_]).norm() < reach) return ReplanTrigger::kNone;
  // The committed plan goes through a narrow place (SE(3) pieces) not yet flown, and is safe:
  // keep it until past that place (a newer plan from a state just before a gap often winds up
  // and loops back instead of going through).
  if (opt_.hold_through_gaps && now < committed_se3_end_ns_) return ReplanTrigger::kNone;
  if (have_state_ && (vehicle_state_.p - last_plan_from_).norm() >= opt_.replan_distance_m)
    return ReplanTrigger::kDistance;
  // Flying the approach to a gap pass's standoff (pass_on_arrival): the pass is due as soon as the
  // vehicle is within arrival_radius of it below arrival_speed (the distance trigger fires only
  // every replan_distance: the last metre went by unchecked and the pass started from rest).
  if (opt_.pass_on_arrival && gap_pass_ && gap_pass_->stage == 0 && have_state_ &&
      (committed_goal_ - gap_pass_->axis.standoff).norm() < 1e-6 &&
      (vehicle_state_.p - gap_pass_->axis.standoff).norm() < opt_.arrival_radius_m &&
      vehicle_state_.v.norm() < opt_.arrival_speed_mps && ns_to_s(now - last_attempt_ns_) >= opt_.min_replan_period_s)
    return ReplanTrigger::kDistance;
  if (opt_.max_plan_age_s > 0 && ns_to_s(now - last_plan_ns_) >= opt_.max_plan_age_s) return ReplanTrigger::kAge;
  if (opt_.replan_on_map && map_new_ && ns_to_s(now - last_attempt_ns_) >= opt_.min_replan_period_s)
    return ReplanTrigger::kMap;
  return ReplanTrigger::kNone;
}

bool RecedingPlanner::admissible_goal(const Eigen::Vector3d& p) const {
  if (!maps_ || !p.allFinite()) return false;
  const double r = plan_vehicle_.radius_m;
  const map::Aabb inner = maps_->bounds.expanded(-(r + opt_.window_margin_m));
  if (inner.empty() || !inner.contains(p)) return false;
  // The inflated HRM's cell (not the LRM's: a coarse LRM cell is free only when every fine cell in it
  // is, and the known space seen through a gap rarely fills whole coarse cells); the ball test
  // below against every obstacle and frontier point is what keeps unknown space out.
  if (maps_->hrm.occupied(p)) return false;
  const double clearance = r + planner_opt_.verify.safety_margin_m +
                           map::snapshot_covering_radius(maps_->hrm_raw.resolution()) + opt_.goal_clearance_m;
  return !maps_->points.any_within(p, clearance);
}

std::optional<Eigen::Vector3d> RecedingPlanner::approach_point(const std::vector<Eigen::Vector3d>& path) const {
  if (!maps_ || !(opt_.approach_m > 0) || path.size() < 2) return std::nullopt;
  const double clear = plan_vehicle_.radius_m + planner_opt_.verify.safety_margin_m;
  auto blocked = [&](std::size_t i) { return maps_->points.any_within(path[i], clear); };
  std::size_t k = 0;
  while (k < path.size() && !blocked(k)) ++k;
  if (k == 0 || k == path.size()) return std::nullopt;
  std::size_t l = k;
  while (l + 1 < path.size() && blocked(l + 1)) ++l;
  // The gap itself: the narrowest waypoint of that run; the way through it: the path from about
  // 0.3 m before to 0.3 m after it (the run can start long before the gap where the path hugs a wall).
  std::size_t m = k;
  double m_clear = 1e300;
  for (std::size_t i = k; i <= l; ++i) {
    std::uint32_t idx = 0;
    double d = 0;
    if (maps_->points.nearest(path[i], clear, idx, d) && d < m_clear) {
      m_clear = d;
      m = i;
    }
  }
  std::size_t i0 = m, i1 = m;
  for (double len = 0; i0 > 0 && len < 0.3; --i0) len += (path[i0] - path[i0 - 1]).norm();
  for (double len = 0; i1 + 1 < path.size() && len < 0.3; ++i1) len += (path[i1 + 1] - path[i1]).norm();
  // Straight back from the gap along the way through it (the run-up the next plan from rest
  // wants): the first admissible point between approach_m and half of it.
  Eigen::Vector3d dir = path[i1] - path[i0];
  if (dir.norm() > 1e-6) {
    dir.normalize();
    for (double d = opt_.approach_m; d >= 0.5 * opt_.approach_m - 1e-9; d -= opt_.goal_step_m) {
      const Eigen::Vector3d q = path[m] - d * dir;
      if (admissible_goal(q)) return q;
    }
  }
  // Else back along the path: the first admissible point at least approach_m before the gap, or
  // the one farthest back if that is still half as far.
  double along = 0;
  std::optional<Eigen::Vector3d> best;
  for (std::size_t i = m; i-- > 0;) {
    along += (path[i + 1] - path[i]).norm();
    if (!admissible_goal(path[i])) continue;
    if (along >= opt_.approach_m) return path[i];
    if (along >= 0.5 * opt_.approach_m) best = path[i];
  }
  return best;
}

Expected<Eigen::Vector3d> RecedingPlanner::local_goal(const Eigen::Vector3d& from, double reach_m) const {
  if (!maps_) return Error(ErrorCode::kFailed, "no map yet");
  if (!has_mission_) return Error(ErrorCode::kFailed, "no mission");
  const Eigen::Vector3d wp = mission_.waypoints[waypoint_];
  const Eigen::Vector3d d = wp - from;
  const double dist = d.norm();
  goal_retreat_m_ = 0.0;
  beyond_gap_.reset();
  if (dist <= reach_m && admissible_goal(wp)) return wp;
  if (dist < 1e-9) return Error(ErrorCode::kFailed, "waypoint ", waypoint_, " is not in known free space");
  if (opt_.goal_flood) {
    internal::FloodGoalOptions fo;
    fo.reach_m = reach_m;
    fo.max_cells = static_cast<std::size_t>(opt_.flood_max_cells);
    fo.offset_weight = opt_.goal_offset_weight;
    fo.min_progress_m = opt_.min_goal_distance_m;
    // What blocks the straight way within 4 m (a wall: the plane fitted to the obstacle points
    // around where the straight way meets it): the flood notes the nearest way past it.
    bool wall = false;
    if (opt_.gap_beyond_wall)
      for (double t = 0.1; t <= std::min(4.0, dist) && !wall; t += 0.05) {
        const Eigen::Vector3d q = from + t * (d / dist);
        std::uint32_t hit = 0;
        double hd = 0;
        if (!maps_->points.nearest(q, 0.06, hit, hd)) continue;
        const Eigen::Vector3d s0 = maps_->points.points()[hit];
        // A wall is made of surfaces seen, not of the frontier of unknown space (the boundary of the
        // cone seen through a gap is as flat: behind a wall it was taken for one more wall, gaps9800).
        if (frontier_like(s0)) continue;
        std::vector<std::uint32_t> idx;
        maps_->points.radius_query(s0, 0.6, idx);
        std::erase_if(idx, [&](std::uint32_t i) { return frontier_like(maps_->points.points()[i]); });
        if (idx.size() < 12) break;
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (std::uint32_t i : idx) mean += maps_->points.points()[i];
        mean /= static_cast<double>(idx.size());
        Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
        for (std::uint32_t i : idx) {
          const Eigen::Vector3d e = maps_->points.points()[i] - mean;
          cov += e * e.transpose();
        }
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
        if (!(es.eigenvalues()(0) < 0.35 * es.eigenvalues()(1))) break;  // not a wall
        Eigen::Vector3d n = es.eigenvectors().col(0);
        if (n.dot(d) < 0) n = -n;
        fo.beyond_origin = s0;
        fo.beyond_normal = n;
        fo.beyond_m = 0.3;
        wall = true;
      }
    // A goal before where the vehicle can stop (along its velocity) makes the plan overshoot and come
    // back: such goals are taken only when nothing lies beyond the stopping point.
    const Eigen::Vector3d v = committed_.empty() ? Eigen::Vector3d::Zero() : planning_start_v_;
    const double speed = v.norm();
    const double stop_dist = speed * speed / (2.0 * 0.5 * plan_vehicle_.a_max_mps2);
    auto beyond_stop = [&](const Eigen::Vector3d& p) {
      return speed < opt_.stop_speed_mps || (p - from).dot(v / speed) >= stop_dist;
    };
    auto fg = flood_->find(*maps_, from, wp, fo, [&](const Eigen::Vector3d& p) {
      return beyond_stop(p) && !near_dead_end(p) && admissible_goal(p);
    });
    if (!fg)
      fg = flood_->find(*maps_, from, wp, fo,
                        [&](const Eigen::Vector3d& p) { return !near_dead_end(p) && admissible_goal(p); });
    // Known free space reaches much farther than any admissible goal (the narrow cone seen through
    // a gap): line up on that gap's axis, standoff before it, so the view through it opens up and
    // the pass goes straight; the replans on the way take a goal behind it once one is admissible.
    const internal::FloodFrontier far = flood_->farthest(*maps_);
    if (far.path.size() > 2 && far.progress_m > (fg ? fg->progress_m : 0.0) + 1.0) {
      if (auto g = gap_axis(far.path)) {
        const double gp = dist - (wp - g->standoff).norm();
        if ((g->standoff - from).norm() >= opt_.min_goal_distance_m && gp > -0.5) {
          goal_retreat_m_ = std::max(0.0, (wp - g->standoff).norm() - dist);
          for (const Eigen::Vector3d& q : far.path)
            goal_retreat_m_ = std::max(goal_retreat_m_, std::min((wp - q).norm() - dist, 1.0));
          return g->standoff;
        }
      }
    }
    // No admissible goal makes progress, and the wall ahead is passable somewhere (the flood got
    // past it through a gap, however far aside and however little of the space behind is known):
    // line up on the nearest such gap's axis, standoff before it.
    // Also when the best goal stays before the wall (the flood's goal in front of it, e.g. at its
    // face on the straight way): flying there first and lining up from there made a loop back.
    const bool fg_past = fg && (fg->p - fo.beyond_origin).dot(fo.beyond_normal) > 0.3;
    if (wall && (!fg || fg->progress_m < 1.0 || (opt_.gap_before_goal && !fg_past))) {
      const internal::FloodFrontier past = flood_->beyond(*maps_);
      // Where that way crosses the wall's face: a point in the opening.
      for (const Eigen::Vector3d& q : past.path) {
        if ((q - fo.beyond_origin).dot(fo.beyond_normal) < 0.0) continue;
        if (auto g = gap_axis_at(Eigen::Vector3d(q + 0.04 * fo.beyond_normal), fo.beyond_normal);
            g && (g->standoff - from).norm() >= opt_.min_goal_distance_m && (wp - g->center).norm() < dist + 3.0) {
          bool given_up = false;
          for (const GivenUpGap& c : given_up_gaps_) given_up = given_up || (c.center - g->center).norm() < 0.5;
          if (given_up) break;
          goal_retreat_m_ = std::max(0.0, (wp - g->standoff).norm() - dist);
          beyond_gap_ = *g;
          return g->standoff;
        }
        break;
      }
    }
    if (fg) {
      goal_retreat_m_ = fg->retreat_m;
      // Keep the committed goal while it is still admissible and about as good: switching between
      // equally good goals zig-zags.
      if (!committed_.empty() && admissible_goal(committed_goal_)) {
        const double committed_progress = dist - (wp - committed_goal_).norm();
        if (committed_progress >= opt_.min_goal_distance_m &&
            (committed_goal_ - from).norm() >= opt_.min_goal_distance_m &&
            fg->progress_m <= committed_progress + opt_.goal_hysteresis_m)
          return committed_goal_;
      }
      // Stop short of what blocks the way on (a wall whose gap is not seen yet): standoff_m of room
      // to see through it and to run up to it once it is.
      if (opt_.standoff_m > 0) {
        const Eigen::Vector3d on = (wp - fg->p).normalized();
        const double clear = plan_vehicle_.radius_m + planner_opt_.verify.safety_margin_m;
        double ahead = 0;
        while (ahead < opt_.standoff_m && !maps_->points.any_within(fg->p + (ahead + 0.05) * on, clear) &&
               !maps_->hrm.occupied(Eigen::Vector3d(fg->p + (ahead + 0.05) * on)))
          ahead += 0.05;
        if (ahead < opt_.standoff_m) {
          const Eigen::Vector3d back = fg->p - (opt_.standoff_m - ahead) * on;
          if ((back - from).norm() >= opt_.min_goal_distance_m &&
              dist - (wp - back).norm() >= opt_.min_goal_distance_m && admissible_goal(back))
            return back;
        }
      }
      return fg->p;
    }
  }
  const Eigen::Vector3d dir = d / dist;
  // Orthonormal sideways basis (u, w) ⊥ dir; u horizontal where possible.
  Eigen::Vector3d u = dir.cross(Eigen::Vector3d::UnitZ());
  if (u.norm() < 1e-6) u = dir.cross(Eigen::Vector3d::UnitX());
  u.normalize();
  const Eigen::Vector3d w = dir.cross(u).normalized();
  const double ring_step = std::max(opt_.goal_step_m, 0.15);
  const double s_max = std::min(reach_m, dist);
  // The first admissible point at a distance s <= s_from along the way (and sideways around it).
  auto search = [&](double s_from, double& s_found) -> std::optional<Eigen::Vector3d> {
    for (double s = s_from; s >= opt_.min_goal_distance_m - 1e-9; s -= opt_.goal_step_m) {
      const Eigen::Vector3d c = from + s * dir;
      s_found = s;
      if (!near_dead_end(c) && admissible_goal(c)) return c;
      for (double rho = ring_step; rho <= opt_.goal_search_radius_m + 1e-9; rho += ring_step) {
        const int n = std::max(6, static_cast<int>(std::ceil(2 * M_PI * rho / ring_step)));
        for (int k = 0; k < n; ++k) {
          const double ang = 2 * M_PI * k / n;
          const Eigen::Vector3d q = c + rho * (std::cos(ang) * u + std::sin(ang) * w);
          if (!near_dead_end(q) && admissible_goal(q)) return q;
        }
      }
    }
    return std::nullopt;
  };
  // The known free point that makes the most progress towards the waypoint, on a lattice over the
  // full horizon (sideways ±2 m, up/down ±1.5 m; score = progress − 0.5 · offset): finds goals
  // beyond a wall, seen through its gap off the straight way, and works after failures shrank the
  // reach.
  auto lattice = [&](double& progress) -> std::optional<Eigen::Vector3d> {
    std::optional<Eigen::Vector3d> best;
    if (!(opt_.goal_lattice_step_m > 0)) return best;
    const double step = opt_.goal_lattice_step_m;
    const double s_end = std::min(opt_.horizon_m, dist);
    double best_score = -1e300;
    for (double s = s_end; s >= opt_.min_goal_distance_m - 1e-9; s -= step)
      for (double a = -2.0; a <= 2.0 + 1e-9; a += step)
        for (double b = -1.5; b <= 1.5 + 1e-9; b += step) {
          const double score = s - 0.5 * std::hypot(a, b);
          if (score <= best_score) continue;
          const Eigen::Vector3d q = from + s * dir + a * u + b * w;
          if (!near_dead_end(q) && admissible_goal(q)) {
            best = q;
            best_score = score;
            progress = s;
          }
        }
    return best;
  };
  double s1 = 0;
  auto g = search(s_max, s1);
  if (g && s1 >= s_max - 1e-6) return *g;  // the straight way is clear up to the reach
  // A lattice goal wins only when it lies beyond what blocked the straight way (at least one goal
  // ball diameter farther), not merely beside it.
  const double ball = plan_vehicle_.radius_m + planner_opt_.verify.safety_margin_m +
                      (maps_ ? map::snapshot_covering_radius(maps_->hrm_raw.resolution()) : 0.0) +
                      opt_.goal_clearance_m;
  double s_lat = 0;
  if (auto gl = lattice(s_lat); gl && (!g || s_lat > s1 + 2 * ball)) return *gl;
  if (g) {
    // Pulled back (something in the way, or unknown space): stop `standoff_m` earlier still, so a
    // vehicle that has to stop there keeps room to run up to a gap when the next plan goes through.
    // Already that near: the pulled-back goal itself (holding there instead deadlocks: from rest
    // the LiDAR often cannot see through the gap far enough for a goal beyond it).
    if (opt_.standoff_m > 0) {
      double s2 = 0;
      if (auto g2 = search(s1 - opt_.standoff_m, s2)) return *g2;
    }
    return *g;
  }
  return Error(ErrorCode::kFailed, "no known free space for a local goal on the way to waypoint ", waypoint_, " (",
               wp.transpose(), ") within ", s_max, " m of (", from.transpose(), ")");
}

RecedingOutcome RecedingPlanner::step(TimeNs now) {
  RecedingOutcome out;
  out.trigger = due(now);
  if (out.trigger == ReplanTrigger::kNone) {
    if (!has_mission_)
      out.reason = "no mission";
    else if (!maps_)
      out.reason = "no map yet";
    else if (committed_.empty() && !have_state_)
      out.reason = "no odometry yet";
    return out;
  }
  const Stopwatch sw;
  if (opt_.gap_retry_after_s > 0)
    std::erase_if(given_up_gaps_, [&](const GivenUpGap& g) { return ns_to_s(now - g.since) > opt_.gap_retry_after_s; });
  out.attempted = true;
  out.plan_id = ++attempts_;
  mission_new_ = false;
  waypoint_advanced_ = false;
  map_new_ = false;
  last_attempt_ns_ = now;
  out.start_time_ns = now + s_to_ns(expected_latency_s());
  bool from_vehicle = false;
  if (committed_.empty()) {
    out.start = traj::State{};  // first plan: from the vehicle's position at rest (hover)
    out.start.p = vehicle_state_.p;
  } else if (off_plan()) {
    // Not on the committed plan any more: plan from the vehicle, extrapolated to the start time.
    const traj::State on = *committed_state(vehicle_stamp_);
    out.start = vehicle_start(out.start_time_ns);
    ++off_plan_starts_;
    from_vehicle = true;
    log::info("receding: the vehicle is ", (vehicle_state_.p - on.p).norm(), " m / ", (vehicle_state_.v - on.v).norm(),
              " m/s off its plan: plan ", out.plan_id, " starts from it");
  } else {
    out.start = *committed_state(out.start_time_ns);
  }
  // At rest with the map's points reaching into the level body (a gap's edge mapped only after a
  // stop ended beside it; the vehicle is there, clear of the real surface by less than the
  // verifier's margin), or in a cell of the inflated HRM (where every search's start is blocked: a
  // verified stop that ended in a gap's mouth, gaps9913, 85 s there): every plan from here fails at
  // t = 0 and the vehicle would never move again. Start instead from the nearest place up to 0.25 m
  // away (within off_plan: the tracker flies there) where the body is clear by 5 cm more and the
  // inflated HRM is free: straight away from the points, or in any of the 26 lattice directions (a
  // body in a gap's mouth has points on both sides; the way out is back along the axis).
  if (Eigen::Vector3d away = Eigen::Vector3d::Zero();
      out.start.v.norm() < 1e-3 && out.start.a.norm() < 1e-3 && maps_ &&
      (body_touches(out.start.p, &away) || maps_->hrm.occupied(out.start.p))) {
    std::vector<Eigen::Vector3d> dirs;
    if (away.norm() > 0.5) dirs.push_back(away.normalized());
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz)
          if (dx != 0 || dy != 0 || dz != 0) dirs.push_back(Eigen::Vector3d(dx, dy, dz).normalized());
    bool moved = false;
    for (double step = 0.01; step <= 0.25 + 1e-9 && !moved; step += 0.01)
      for (const Eigen::Vector3d& u : dirs)
        if (const Eigen::Vector3d q = out.start.p + step * u;
            !body_touches(q, nullptr, 0.05) && !maps_->hrm.occupied(q)) {
          log::info("receding: the body at rest at (", out.start.p.transpose(),
                    ") touches map points or sits in the inflated map: plan ", out.plan_id, " starts ", step,
                    " m away, at (", q.transpose(), ")");
          out.start.p = q;
          ++nudges_;
          moved = true;
          break;
        }
  }
  // No attempt after all (the plan being flown already does what this one would): not counted.
  auto skip = [&](const char* why) {
    out.attempted = false;
    out.reason = why;
    --attempts_;
    if (from_vehicle) --off_plan_starts_;
    return out;
  };
  auto fail = [&](std::string why, bool shrink = true) {
    ++fail_streak_;
    out.ok = false;
    out.reason = std::move(why);
    failed_ = true;
    last_failure_ns_ = now;
    if (shrink) reach_scale_ = std::max(opt_.min_reach_fraction, reach_scale_ * opt_.failure_shrink);
    state_ = RecedingState::kFailed;
    if (unsafe_ && opt_.safe_stop && !out.late) try_safe_stop(out, now);
    out.wall_time_s = sw.elapsed_s();
    return out;
  };
  const double reach = opt_.horizon_m * reach_scale_;
  Expected<Eigen::Vector3d> goal = Error(ErrorCode::kFailed, "no local goal");
  // Stuck at rest (e.g. just before a wall whose gap it cannot see through or plan into from
  // there): back off along the way, so the LiDAR sees through the gap at a shallower angle and the
  // next plan has room to run up.
  const bool at_rest = !have_state_ || vehicle_state_.v.norm() < opt_.stop_speed_mps;
  if (opt_.retreat_after > 0 && fail_streak_ >= opt_.retreat_after && at_rest) {
    fail_streak_ = 0;
    // The first time stuck here: back off; again (the plans from the back-off point failed too, or
    // brought the vehicle back to the same place): the explore viewpoints around it, one per time,
    // so the situation changes every time instead of repeating the same problem.
    std::size_t here = 0;
    for (const auto& q : stuck_at_) here += (q - out.start.p).norm() < 1.5;
    if (stuck_at_.size() < 64) stuck_at_.push_back(out.start.p);
    if (here > 0) {
      if (auto eg = next_viewpoint(out.start.p)) {
        goal = *eg;
        out.recovery = "explore";
        log::info("receding: recovery explore: ", opt_.retreat_after, " failures in a row at rest, stuck here ",
                  here + 1, " times: viewpoint ", explore_->next, " at (", eg->transpose(), ")");
      }
    }
    const Eigen::Vector3d away = mission_.waypoints[waypoint_] - out.start.p;
    if (!goal && away.norm() > 1e-6) {
      const Eigen::Vector3d back = -away.normalized();
      for (double d = opt_.retreat_m; d >= opt_.min_goal_distance_m; d -= opt_.goal_step_m) {
        const Eigen::Vector3d q = out.start.p + d * back;
        if (admissible_goal(q)) {
          goal = q;
          out.recovery = "back_off";
          ++recoveries_;
          log::info("receding: recovery back_off: ", opt_.retreat_after, " failures in a row at rest: backing off ", d,
                    " m to (", q.transpose(), ")");
          break;
        }
      }
    }
  }
  bool early_pass = false;
  if (!goal && gap_pass_) {
    GapPass& gp = *gap_pass_;
    const double behind = (out.start.p - gp.axis.center).dot(gp.axis.normal);
    // The goal of the plan through: straight along the axis, as far behind as the known free space
    // allows.
    auto pass_goal = [&]() -> std::optional<Eigen::Vector3d> {
      // The mission's goal itself when it lies just behind the gap, within 30 degrees of its axis
      // (a goal 1.7 m behind the last wall: the pass went 0.8 m past it and came back).
      if (waypoint_ + 1 == mission_.waypoints.size()) {
        const Eigen::Vector3d e = mission_.waypoints.back() - gp.axis.center;
        const double along = e.dot(gp.axis.normal);
        if (along >= 0.8 && along <= 2.5 && (e - along * gp.axis.normal).norm() <= std::tan(M_PI / 6) * along &&
            admissible_goal(mission_.waypoints.back()))
          return mission_.waypoints.back();
      }
      for (const double d : {2.5, 2.0, 1.6, 1.3, 1.0, 0.8})
        if (const Eigen::Vector3d q = gp.axis.center + d * gp.axis.normal; admissible_goal(q)) return q;
      return std::nullopt;
    };
    const bool resting = at_rest && committed_finished(now);
    if (behind > 0.3) {
      log::info("receding: recovery done: through the gap at (", gp.axis.center.transpose(), ")");
      passed_gap_ = PassedGap{gp.axis, now};
      gap_pass_.reset();
    } else if (gp.stage == 0) {
      // There (at rest; with pass_on_arrival already on the last arrival_radius below
      // arrival_speed, coming to it along the axis: the pass starts without the stop).
      // Arriving means flying the approach to this standoff: a vehicle at rest elsewhere within the
      // arrival radius (where a failed plan left it, 0.4 m below the standoff in the demo) looked
      // through the gap from there, saw too little behind it and gave the pass up, three times.
      const bool arriving = opt_.pass_on_arrival && out.start.v.norm() < opt_.arrival_speed_mps &&
                            !committed_.empty() && (committed_goal_ - gp.axis.standoff).norm() < 1e-6;
      const double there = arriving ? std::max(0.3, opt_.arrival_radius_m) : 0.3;
      if ((out.start.p - gp.axis.standoff).norm() < there && (resting || arriving)) {
        gp.stage = 1;
        gp.stage_since = now;
      } else if ((committed_goal_ - gp.axis.standoff).norm() < 1e-6 && !committed_.empty() && !unsafe_ &&
                 out.trigger != ReplanTrigger::kOffPlan) {
        // On the way to the standoff already (off that plan — the tracker braked, a gust — it is
        // planned again from the vehicle: skipping then would leave it hovering off the plan).
        // With pass_early, the plan through from the moving state once the space behind the gap on
        // its axis is known (a few tries; a failed one keeps the approach being flown).
        std::optional<Eigen::Vector3d> through;
        if (opt_.pass_early && gp.early_tries < 4 && (gp.early_tries == 0 || ns_to_s(now - gp.early_at) >= 0.3) &&
            behind < -0.3)
          through = pass_goal();
        if (!through) return skip("lining up before the gap");
        ++gp.early_tries;
        gp.early_at = now;
        goal = *through;
        out.recovery = "pass";
        early_pass = true;
      } else if (admissible_goal(gp.axis.standoff)) {
        goal = gp.axis.standoff;
        out.recovery = "approach";
      } else {
        gap_pass_.reset();
      }
    }
    if (gap_pass_ && gp.stage == 1 && !goal) {
      // Through, straight along the axis, as far behind as the known free space allows.
      if (auto q = pass_goal()) goal = *q;
      if (goal) {
        out.recovery = "pass";
        if (const double looked = ns_to_s(now - gp.stage_since); gp.tries == 0 && looked > 0.2)
          log::info("receding: looked through the gap at (", gp.axis.center.transpose(), ") for ", looked,
                    " s before a goal behind it was known");
        if (++gp.tries > 4 || gp.commits > 4) {
          log::info("receding: recovery gave up: ", gp.tries - 1, " plans through the gap at (",
                    gp.axis.center.transpose(), ") failed, ", gp.commits, " committed turned unsafe");
          if (given_up_gaps_.size() < 32) given_up_gaps_.push_back(GivenUpGap{gp.axis.center, now});
          gap_pass_.reset();
          goal = Error(ErrorCode::kFailed, "no local goal");
          out.recovery.clear();
        }
      } else if (ns_to_s(now - gp.stage_since) < opt_.look_through_s) {
        return skip("looking through the gap");  // until the space behind it on the axis is known
      } else {
        log::info("receding: recovery gave up: the space behind the gap at (", gp.axis.center.transpose(),
                  ") stayed unknown");
        if (given_up_gaps_.size() < 32) given_up_gaps_.push_back(GivenUpGap{gp.axis.center, now});
        gap_pass_.reset();
      }
    }
  }
  if (!goal && approach_) {
    // Lined up before the narrow place where the last plan failed: go there first (at rest), then
    // plan through from there.
    if ((out.start.p - *approach_).norm() >= opt_.min_goal_distance_m && admissible_goal(*approach_)) {
      goal = *approach_;
      out.recovery = "approach";
    }
  }
  approach_.reset();
  planning_start_v_ = out.start.v;
  if (!goal && view_) {
    // On the way to a recovery viewpoint (explore, back_off): the routine replans keep going there
    // (each would otherwise pick the same local goal that left the vehicle stuck, and it never got
    // to the view), unless the known free space now leads on — a goal at least 1 m closer to the
    // waypoint than where it was stuck (the gap seen from the way there).
    const Eigen::Vector3d wp = mission_.waypoints[waypoint_];
    if (view_->waypoint != waypoint_ || (out.start.p - view_->goal).norm() < 0.3 ||
        (committed_finished(now) && (committed_goal_ - view_->goal).norm() < 1e-6)) {
      view_.reset();  // there (or the mission moved on): plan as usual from here
    } else if (auto lg = local_goal(out.start.p, reach); lg && (wp - *lg).norm() < view_->stuck_to_go_m - 1.0) {
      log::info("receding: recovery ", view_->kind, " ended on the way: a way on is known from (",
                out.start.p.transpose(), ")");
      view_.reset();
      goal = lg;
    } else if ((out.trigger == ReplanTrigger::kDistance || out.trigger == ReplanTrigger::kAge ||
                out.trigger == ReplanTrigger::kMap) &&
               (committed_goal_ - view_->goal).norm() < 1e-6 && !unsafe_) {
      return skip("on the way to a recovery viewpoint");
    } else if ((out.start.p - view_->goal).norm() >= opt_.min_goal_distance_m && admissible_goal(view_->goal)) {
      goal = view_->goal;  // replanned there (the plan there became unsafe, failed, ...)
      out.recovery = view_->kind;
    } else {
      view_.reset();
    }
  }
  if (!goal) {
    // Past every dead end (closer to the waypoint by a metre): forget them, and the exploration.
    const double to_go = (mission_.waypoints[waypoint_] - out.start.p).norm();
    bool past = !dead_ends_.empty();
    for (const auto& d : dead_ends_) past = past && to_go < (mission_.waypoints[waypoint_] - d).norm() - 1.0;
    if (past) {
      dead_ends_.clear();
      explore_.reset();
    }
    bool past_stuck = !stuck_at_.empty();
    for (const auto& d : stuck_at_) past_stuck = past_stuck && to_go < (mission_.waypoints[waypoint_] - d).norm() - 1.0;
    if (past_stuck) stuck_at_.clear();
    auto lg = local_goal(out.start.p, reach);
    if (!lg && at_rest && committed_finished(now) && !near_dead_end(out.start.p) && dead_ends_.size() < 32) {
      dead_ends_.push_back(out.start.p);
      log::info("receding: dead end at (", out.start.p.transpose(), "): no known free space makes progress from here");
      lg = local_goal(out.start.p, reach);  // elsewhere along what blocks the way
    }
    if (lg) {
      last_failure_no_goal_ = false;
      goal = lg;
      if (beyond_gap_ && !gap_pass_) {
        // Lining up with a gap past the wall ahead: kept to (a gap pass) until through or given up,
        // not re-decided every replan (from the standoff the straight way looks better again, and
        // back at the wall the gap again: it shuttled between them).
        gap_pass_ = GapPass{*beyond_gap_, 0, 0, now, 0, 0};
        out.recovery = "approach";
        ++recoveries_;
        log::info("receding: recovery approach: the wall ahead is passable at the gap at (",
                  beyond_gap_->center.transpose(), "); lining up on its axis at (", beyond_gap_->standoff.transpose(),
                  ")");
      }
    } else if (at_rest && committed_finished(now) && last_failure_no_goal_) {
      // Stuck before something whose way through is not known: look at it from elsewhere.
      if (auto eg = next_viewpoint(out.start.p)) {
        goal = *eg;
        out.recovery = "explore";
        log::info("receding: recovery explore: no known way on from (", out.start.p.transpose(), "); viewpoint ",
                  explore_->next, " at (", eg->transpose(), ")");
      }
    }
    if (!goal) {
      last_failure_no_goal_ = true;
      return fail(lg.status().message());
    }
  }
  out.goal = traj::State{};
  out.goal.p = *goal;  // at rest: v = a = j = 0
  if ((out.goal.p - out.start.p).norm() < opt_.min_goal_distance_m) {
    const bool at_final = waypoint_ + 1 >= mission_.waypoints.size() &&
                          (out.start.p - mission_.waypoints.back()).norm() < mission_.goal_radius_m;
    if (!at_final)
      return fail(str("local goal (", out.goal.p.transpose(), ") is only ", (out.goal.p - out.start.p).norm(),
                      " m from the start: no progress possible in the known free space"));
    // Already stopping at the goal: nothing to plan.
    out.attempted = false;
    out.reason = "at the goal";
    failed_ = false;
    return out;
  }
  // The plan through a gap pass's gap: in the map with its pass tube (pass_tube_radius).
  attempt_tube_.reset();
  const map::DualMap* plan_maps = &*maps_;
  if (out.recovery == "pass" && gap_pass_ && opt_.pass_tube_radius_m > 0 && maps_->frontier_at_centres) {
    auto tube = carve_tube(*maps_, gap_pass_->axis);
    if (!tube) log::warn("receding: ", tube.status().message());
    if (tube && !tube->cells.empty()) {
      attempt_tube_ = std::move(*tube);
      plan_maps = &attempt_tube_->maps;
    }
  }
  out.result = planner_->plan(*plan_maps, out.start, out.goal);
  // About to stop: the committed plan ends within 1 s (the line-ups below wait for that).
  const bool stopping = committed_.empty() || ns_to_s(committed_start_ns_ - now) + committed_.duration() < 1.0;
  if (!out.result.ok) {
    dump_failure(*maps_, out.start, out.goal.p, out.plan_id, out.result.reason);
    // A narrow place's SE(3) sub-problem failed: next, line up before it on its axis (once per
    // narrow place: not after a failed plan to the approach point itself).
    // Only when the vehicle is about to stop (the committed plan ends within 1 s): while it flies on a
    // plan that goes on, the next attempt from further along (with more of the gap mapped) is the
    // better try.
    // Or, for a gap whose axis is known, while the vehicle is still farther from it than the
    // standoff: lining up is then on the way, and from the axis the LiDAR sees straight through.
    if (out.recovery.empty() && fail_streak_ >= 1 && !gap_pass_)
      for (const SegmentReport& seg : out.result.segments) {
        if (seg.hrs_path.empty()) continue;
        auto g = gap_axis(seg.hrs_path);
        const bool early = g && opt_.early_line_up && (g->center - out.start.p).dot(g->normal) > opt_.approach_m + 0.5;
        if (!stopping && !early) break;
        if (g) {
          gap_pass_ = GapPass{*g, 0, 0, now, 0, 0};
          ++recoveries_;
          log::info("receding: recovery approach: SE(3) failed in the gap at (", g->center.transpose(),
                    "); lining up on its axis at (", g->standoff.transpose(), ") to look through and pass straight");
        } else if (auto a = approach_point(seg.hrs_path);
                   a && (*a - out.start.p).norm() >= opt_.min_goal_distance_m + 0.2) {
          approach_ = *a;
          ++recoveries_;
          log::info("receding: recovery approach: SE(3) failed in a narrow place; next goal (", a->transpose(),
                    "), before it on its HRS path");
        }
        break;
      }
    return fail(out.result.reason.empty() ? "planner failed (no reason given)" : out.result.reason,
                !early_pass);  // a failed early try keeps the approach: nothing to shrink
  }
  if (attempt_tube_ && centre_in_tube_cells(out.result.traj, *attempt_tube_)) {
    dump_failure(*maps_, out.start, out.goal.p, out.plan_id, "tube");
    return fail(str("the plan through the gap at (", attempt_tube_->axis.center.transpose(),
                    ") leaves the known free space behind it: its centre enters unknown cells"),
                !early_pass);
  }
  // The plan's path, every 5 cm: what the checks below look at.
  const std::vector<Eigen::Vector3d> path = traj::resample_by_length(out.result.traj, 0.05);
  // No loops, except on the way of a recovery.
  if ((out.recovery.empty() || early_pass) && opt_.max_turning_deg < 3600) {
    const double turning = traj::max_turning_within(path, opt_.loop_window_m);
    if (turning > opt_.max_turning_deg * M_PI / 180.0) {
      ++loops_rejected_;
      dump_failure(*maps_, out.start, out.goal.p, out.plan_id, "loop");
      // A loop to run up to a gap from right before it (at rest 0.5 m in front of it, gaps10305:
      // eight such plans in a row, then explore): line up on the gap's axis at its standoff and pass
      // straight from there, as after a failed SE(3) sub-problem.
      if (!early_pass && !gap_pass_ && stopping)
        if (auto g = gap_axis(path)) {
          gap_pass_ = GapPass{*g, 0, 0, now, 0, 0};
          ++recoveries_;
          log::info("receding: recovery approach: the plan loops to run up to the gap at (", g->center.transpose(),
                    "); lining up on its axis at (", g->standoff.transpose(), ")");
        }
      return fail(str("the plan loops: its path turns ", turning * 180.0 / M_PI, " deg within ", opt_.loop_window_m,
                      " m (at most ", opt_.max_turning_deg, ")"));
    }
  }
  // A gap pass flies along the gap's axis: a plan through it that first swings off the axis by more
  // than pass_swing_m beyond where it starts (a wind-up the optimiser settled in: 1.7 m sideways and
  // back before the gap, gaps9814) is not committed; the next attempt, from further along, is.
  // Not for ever: after two such plans from the standoff, the next is taken (a steeply tilted gap
  // near a side wall may need the swing: 25 s shuttling between its standoff and its wall, gaps10054).
  if (out.recovery == "pass" && gap_pass_ && (opt_.pass_swing_m > 0 || opt_.pass_backtrack_m > 0) &&
      (early_pass || gap_pass_->shape_rejects < 2)) {
    const GapAxis& ax = gap_pass_->axis;
    const AxisDeviation dev = axis_deviation(path, ax);
    const bool swings = opt_.pass_swing_m > 0 && dev.swing > opt_.pass_swing_m;
    const bool backs = opt_.pass_backtrack_m > 0 && dev.backtrack > opt_.pass_backtrack_m;
    if ((swings || backs) && !early_pass) ++gap_pass_->shape_rejects;
    if (swings) {
      dump_failure(*maps_, out.start, out.goal.p, out.plan_id, "swing");
      return fail(str("the plan through the gap at (", ax.center.transpose(), ") swings ", dev.swing,
                      " m farther off its axis than it starts, before the gap"),
                  !early_pass);
    }
    if (backs) {
      dump_failure(*maps_, out.start, out.goal.p, out.plan_id, "backtrack");
      return fail(str("the plan through the gap at (", ax.center.transpose(), ") goes ", dev.backtrack,
                      " m back along its axis before it (a wind-up)"),
                  !early_pass);
    }
  }
  // Right after a gap pass, no plan back through that gap (the space behind the wall is still being
  // mapped: a plan around through the front and the same gap again flew 5 s more, gaps9700); the
  // next scans show the way on.
  // The line-up on the next gap's axis (recovery "approach") included: one from just behind a wall
  // went back through its gap and around (gaps10002), and its verified stop 5 m back through it.
  const bool onward = out.recovery.empty() || out.recovery == "approach";
  if (onward && passed_gap_ && opt_.no_return_s > 0 && ns_to_s(now - passed_gap_->since) < opt_.no_return_s) {
    for (const Eigen::Vector3d& q : path)
      if ((q - passed_gap_->axis.center).dot(passed_gap_->axis.normal) < -0.2)
        return fail(
            str("the plan flies back through the gap just passed at (", passed_gap_->axis.center.transpose(), ")"),
            false);
  }
  // Much longer than its way (a plan from behind a wall back through its gap and around to a goal
  // beside the start, gaps10107): not committed while the committed plan is safe and still flying.
  const bool routine = out.trigger == ReplanTrigger::kDistance || out.trigger == ReplanTrigger::kAge ||
                       out.trigger == ReplanTrigger::kMap || out.trigger == ReplanTrigger::kRetry;
  if (opt_.max_path_stretch >= 1 && routine && onward && !unsafe_ && !from_vehicle && !committed_.empty() &&
      !committed_finished(now) && path.size() > 1) {
    const double length = traj::polyline_length(path);
    const double straight = (out.goal.p - out.start.p).norm();
    if (length > opt_.max_path_stretch * straight + 2.0)
      return fail(str("the plan's path is ", length, " m long for ", straight,
                      " m from its start to its goal: the committed plan is kept"),
                  false);
  }
  // A plan that first moves away from the waypoint by more than 0.5 m along a way the known free
  // space demands (around a wall to a gap far aside, back into the cone the LiDAR saw): a detour,
  // logged and reported as a recovery. One that moves away without such a need is not labelled.
  if (out.recovery.empty() && goal_retreat_m_ > 0.3) {
    const Eigen::Vector3d wp = mission_.waypoints[waypoint_];
    double best = 1e300, rise = 0.0;
    for (const Eigen::Vector3d& q : path) {
      const double d = (wp - q).norm();
      best = std::min(best, d);
      rise = std::max(rise, d - best);
    }
    if (rise > 0.5) {
      out.recovery = "detour";
      ++recoveries_;
      log::info("receding: recovery detour: the known free way to (", out.goal.p.transpose(), ") leads ", rise,
                " m away from waypoint ", waypoint_, " first");
    }
  }
  // Finished after its own start time: the vehicle has flown on along the committed plan, and this
  // one may diverge from it before it arrives (the tracker would jump back). Not committed; the
  // latency estimate learns from it.
  if (clock_ != nullptr) {
    const TimeNs done = clock_->now();
    report_latency(ns_to_s(done - now));
    // A plan from rest where the vehicle holds still (no committed plan yet, or the committed one
    // ends at that state before this one's start time) is as valid when it is done: it starts then
    // (the first plan of every flight used to be thrown away for taking 0.1-0.2 s of tn clock).
    const bool from_rest = out.start.v.norm() < 1e-6 && out.start.a.norm() < 1e-6 && out.start.j.norm() < 1e-6 &&
                           committed_finished(out.start_time_ns);
    if (done > out.start_time_ns + s_to_ns(opt_.late_tolerance_s) && from_rest) {
      log::debug("receding: plan ", out.plan_id, " from rest finished ", ns_to_s(done - out.start_time_ns),
                 " s after its start time: starts when done");
      out.start_time_ns = done + s_to_ns(opt_.late_tolerance_s);
    } else if (done > out.start_time_ns + s_to_ns(opt_.late_tolerance_s)) {
      ++late_;
      out.late = true;
      return fail(str("plan finished ", ns_to_s(done - out.start_time_ns), " s after its start time (planning took ",
                      ns_to_s(done - now), " s on the tn clock, expected ", ns_to_s(out.start_time_ns - now),
                      " s): not committed"),
                  false);
    }
  }
  if (!out.result.refined && planner_opt_.refine)
    log::info("receding: plan ", out.plan_id, " committed unrefined (", out.result.traj.duration(),
              " s): ", out.result.refine_note.substr(0, 240));
  if (const char* all = std::getenv("TN_RECEDING_DUMP_ALL"); all != nullptr && *all == '1')
    dump_failure(*maps_, out.start, out.goal.p, out.plan_id, "committed");
  if (early_pass && gap_pass_) {
    log::info("receding: recovery pass: through the gap at (", gap_pass_->axis.center.transpose(),
              ") from the way to its standoff (try ", gap_pass_->early_tries, ")");
    gap_pass_->stage = 1;
    gap_pass_->stage_since = now;
  }
  if (out.recovery == "pass" && gap_pass_ && !early_pass) {
    // A committed plan through is no failed try (it may still turn unsafe as the gap's edges are
    // mapped; then the next one is planned in the better map): counted apart.
    gap_pass_->tries = std::max(0, gap_pass_->tries - 1);
    ++gap_pass_->commits;
  }
  commit(out, now);
  if (attempt_tube_) tube_ = std::move(attempt_tube_);  // checked in its tube's map from now on
  attempt_tube_.reset();
  if (out.recovery == "explore" || out.recovery == "back_off") {
    if (!view_ || (view_->goal - out.goal.p).norm() > 1e-6)
      view_ = PendingView{out.goal.p, out.recovery, (mission_.waypoints[waypoint_] - out.start.p).norm(), waypoint_};
  } else {
    view_.reset();
  }
  out.wall_time_s = sw.elapsed_s();
  return out;
}

bool RecedingPlanner::try_safe_stop(RecedingOutcome& out, TimeNs now) {
  if (committed_.empty() || !maps_) return false;
  // From where the tracker will be when the stop takes over: the committed state a latency after
  // now (the failed attempt took time), or the vehicle's own state when it is off that plan.
  const TimeNs t_now = clock_ != nullptr ? std::max(now, clock_->now()) : now;
  const TimeNs t0 = t_now + s_to_ns(opt_.planning_latency_s);
  const traj::State s = off_plan() ? vehicle_start(t0) : *committed_state(t0);
  // The gentlest brake that passes: durations from a deceleration of 1/4, 1/2, 3/4 of a_max (and
  // 1.4 times longer), rest points where a smooth brake from that speed ends (0.3-0.5·v·T on).
  verify::VerifyReport rep;
  for (const double level : {0.25, 0.5, 0.75})
    for (const double k : {1.4, 1.0})
      for (const double f : {0.5, 0.4, 0.3})
        for (const traj::PieceKind kind : {traj::PieceKind::kR3, traj::PieceKind::kSE3}) {
          const double T = k * std::max(0.5, 2.0 * s.v.norm() / (level * plan_vehicle_.a_max_mps2));
          traj::State e;
          e.p = s.p + f * T * s.v;
          traj::Piece pc = traj::min_snap_fixed_time(s, e, T);
          pc.kind = kind;
          traj::Trajectory stop({pc});
          rep = verify::verify(stop, maps_->points, plan_vehicle_, planner_opt_.verify);
          if (!rep.ok) continue;
          log::warn("receding: plan ", out.plan_id, " failed with the committed plan unsafe: a verified stop at (",
                    e.p.transpose(), ") in ", T, " s replaces it");
          out.start = s;
          out.start_time_ns = t0;
          out.goal = e;
          out.result = PlanResult{};
          out.result.ok = true;
          out.result.traj = stop;
          out.recovery = "stop";
          ++recoveries_;
          install(out, now);  // not a plan of the mission: the failure and its streak stand
          failed_ = true;
          last_failure_ns_ = now;
          view_.reset();
          return true;
        }
  log::warn("receding: no verified stop from the unsafe committed plan (last try: ", rep.summary(), ")");
  return false;
}

void RecedingPlanner::update_se3_end() {
  committed_se3_end_ns_ = 0;
  // The hold lasts until the vehicle is past the last narrow place: the last instant of each run of
  // SE(3) pieces where the body sphere (r + the verifier's margin) would not fit, then
  // hold_past_gap_m farther along the plan. An SE(3) block often runs on to the plan's end (a local
  // goal just behind the wall): holding until then lets the vehicle come to rest there instead of
  // replanning on from behind the gap. (Not the tightest instant: a tilted approach can pass closer
  // to the wall's face before the gap than through it, and a replan before the gap winds up.)
  // hold_past_gap_m = 0, or no such instant: until the run's last SE(3) piece ends.
  const double past = opt_.hold_past_gap_m;
  constexpr double kDt = 0.01;  // [s] sampling
  const double sphere = plan_vehicle_.radius_m + planner_opt_.verify.safety_margin_m;
  double t0 = 0, t_hold = 0, narrow_t = -1;
  bool in_run = false;
  const auto& pcs = committed_.pieces();
  auto close_run = [&](double t_run_end) {
    if (narrow_t < 0) {
      t_hold = t_run_end;
      return;
    }
    const Eigen::Vector3d at = committed_.position(narrow_t);
    double t = narrow_t;
    while (t < committed_.duration() && (committed_.position(t) - at).norm() < past) t += kDt;
    t_hold = std::min(t, committed_.duration());
  };
  for (const traj::Piece& pc : pcs) {
    if (pc.kind == traj::PieceKind::kSE3) {
      if (!in_run) {
        in_run = true;
        narrow_t = -1;
      }
      for (double tau = 0; maps_ && past > 0 && tau <= pc.duration + 1e-9; tau += kDt)
        if (maps_->points.any_within(committed_.position(t0 + tau), sphere)) narrow_t = t0 + tau;
    } else if (in_run) {
      in_run = false;
      close_run(t0);
    }
    t0 += pc.duration;
  }
  if (in_run) close_run(t0);
  if (t_hold > 0) committed_se3_end_ns_ = committed_start_ns_ + s_to_ns(t_hold);
}

void RecedingPlanner::commit(RecedingOutcome& out, TimeNs now) {
  install(out, now);
  failed_ = false;
  reach_scale_ = 1.0;
  fail_streak_ = 0;
  ++successes_;
}

void RecedingPlanner::install(RecedingOutcome& out, TimeNs now) {
  out.ok = true;
  out.traj = out.result.traj;
  committed_ = out.traj;
  tube_.reset();  // (step() gives a plan through a pass tube its tube after this)
  committed_start_ns_ = out.start_time_ns;
  update_se3_end();
  committed_id_ = out.plan_id;
  committed_goal_ = out.goal.p;
  last_plan_from_ = have_state_ ? vehicle_state_.p : out.start.p;
  last_plan_ns_ = now;
  unsafe_ = false;
  unsafe_reason_.clear();
  state_ = RecedingState::kFlying;
}

traj::State RecedingPlanner::vehicle_start(TimeNs t) const {
  traj::State s;  // a = j = 0
  s.v = vehicle_state_.v;
  s.p = vehicle_state_.p + vehicle_state_.v * std::max(0.0, ns_to_s(t - vehicle_stamp_));
  return s;
}

RecedingPlanner::AxisDeviation RecedingPlanner::axis_deviation(const std::vector<Eigen::Vector3d>& path,
                                                               const GapAxis& ax) {
  AxisDeviation d;
  if (path.empty()) return d;
  auto off_axis = [&](const Eigen::Vector3d& e) { return (e - e.dot(ax.normal) * ax.normal).norm(); };
  const double l0 = off_axis(path.front() - ax.center);
  double farthest = -1e300;
  for (const Eigen::Vector3d& q : path) {
    const Eigen::Vector3d e = q - ax.center;
    const double along = e.dot(ax.normal);
    if (along > -0.1) break;  // at the gap
    farthest = std::max(farthest, along);
    d.swing = std::max(d.swing, off_axis(e) - l0);
    d.backtrack = std::max(d.backtrack, farthest - along);
  }
  return d;
}

namespace {
// The planning map puts a frontier cell's point at the cell's centre, origin + (g + 0.5)·h exactly,
// and an occupied cell's at its surface point (the mean return, off the centre on some axis but
// for the rare cell whose returns average to it: such a point is then taken for frontier, which
// only thins a wall's points).
bool at_cell_centre(const Eigen::Vector3d& p, double h) {
  for (int i = 0; i < 3; ++i)
    if (const double u = p[i] / h; std::abs(u - std::floor(u) - 0.5) > 1e-6) return false;
  return true;
}

bool index_less(const Eigen::Vector3i& a, const Eigen::Vector3i& b) {
  return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
}
}  // namespace

Expected<map::DualMap> carve_pass_tube(const map::DualMap& maps, const Eigen::Vector3d& center,
                                       const Eigen::Vector3d& normal, double radius, double length,
                                       const VehicleConfig& vehicle, const map::DualMapOptions& options,
                                       std::vector<Eigen::Vector3i>* cells) {
  const double h = maps.hrm_raw.resolution();
  if (cells != nullptr) cells->clear();
  map::PointCloud kept;
  kept.reserve(maps.points.points().size());
  for (const Eigen::Vector3d& p : maps.points.points()) {
    const Eigen::Vector3d e = p - center;
    const double along = e.dot(normal);
    const bool inside = along > 0.07 && along < length && (e - along * normal).norm() < radius;
    if (inside && maps.frontier_at_centres && at_cell_centre(p, h)) {
      if (cells != nullptr) cells->push_back(maps.hrm_raw.to_index(p));
    } else {
      kept.push_back(p);
    }
  }
  if (cells != nullptr) std::sort(cells->begin(), cells->end(), index_less);
  auto m = map::build_dual_map(std::move(kept), maps.bounds, vehicle, options);
  if (!m) return m.status().with_context("the pass tube's map");
  m->frontier_at_centres = maps.frontier_at_centres;
  return m;
}

bool trajectory_enters_cells(const traj::Trajectory& traj, const map::VoxelGrid& grid,
                             const std::vector<Eigen::Vector3i>& cells, double max_speed_mps) {
  if (cells.empty() || traj.empty()) return false;
  const double dt = std::max(1e-3, 0.25 * grid.resolution() / std::max(1.0, max_speed_mps));
  for (double t = 0.0;; t += dt) {
    const Eigen::Vector3i c = grid.to_index(traj.position(std::min(t, traj.duration())));
    if (std::binary_search(cells.begin(), cells.end(), c, index_less)) return true;
    if (t >= traj.duration()) return false;
  }
}

Expected<RecedingPlanner::PassTube> RecedingPlanner::carve_tube(const map::DualMap& maps, const GapAxis& axis) const {
  // ~10 ms for a 24 m window (the maps are built again from the points kept).
  PassTube tube;
  tube.axis = axis;
  auto m = carve_pass_tube(maps, axis.center, axis.normal, opt_.pass_tube_radius_m, opt_.pass_tube_length_m,
                           plan_vehicle_, planner_opt_.map, &tube.cells);
  if (!m) return m.status();
  tube.maps = std::move(*m);
  return tube;
}

bool RecedingPlanner::centre_in_tube_cells(const traj::Trajectory& traj, const PassTube& tube) const {
  return trajectory_enters_cells(traj, tube.maps.hrm_raw, tube.cells, plan_vehicle_.v_max_mps);
}

bool RecedingPlanner::frontier_like(const Eigen::Vector3d& p) const {
  // See at_cell_centre. Maps built from clouds (tests, tn plan) have no frontier.
  return maps_ && maps_->frontier_at_centres && at_cell_centre(p, maps_->hrm_raw.resolution());
}

bool RecedingPlanner::body_touches(const Eigen::Vector3d& p, Eigen::Vector3d* away, double extra_m) const {
  if (!maps_) return false;
  // The verifier's body at rest (level), its margin and 5 mm (+ extra_m) more.
  const double a = plan_vehicle_.radius_m + planner_opt_.verify.safety_margin_m + 0.005 + extra_m;
  const double c = plan_vehicle_.half_height_m + planner_opt_.verify.safety_margin_m + 0.005 + extra_m;
  std::vector<std::uint32_t> idx;
  maps_->points.radius_query(p, a, idx);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (std::uint32_t i : idx) {
    const Eigen::Vector3d e = maps_->points.points()[i] - p;
    if ((e.x() * e.x() + e.y() * e.y()) / (a * a) + e.z() * e.z() / (c * c) < 1.0) {
      sum += e;
      ++n;
    }
  }
  if (n == 0) return false;
  if (away != nullptr) {
    if (sum.norm() < 1e-9) return false;  // surrounded: no way out that is away from them all
    *away = -sum.normalized();
  }
  return true;
}

std::optional<Eigen::Vector3d> RecedingPlanner::approach_on_axis(const std::vector<Eigen::Vector3d>& path) const {
  auto g = gap_axis(path);
  if (!g) return std::nullopt;
  return g->standoff;
}

std::optional<RecedingPlanner::GapAxis> RecedingPlanner::gap_axis(const std::vector<Eigen::Vector3d>& path) const {
  if (!maps_ || !(opt_.approach_m > 0) || path.size() < 2) return std::nullopt;
  // The gap: the narrowest waypoint of the first run where the sphere does not fit; the way through:
  // the path from about 0.3 m before to 0.3 m after it.
  const double clear = plan_vehicle_.radius_m + planner_opt_.verify.safety_margin_m;
  std::size_t k = 0;
  while (k < path.size() && !maps_->points.any_within(path[k], clear)) ++k;
  if (k == 0 || k == path.size()) return std::nullopt;
  // The narrowest waypoint within the first 0.6 m of that run: the wall's opening. Farther on, the
  // run can go on through a tube of unknown space's frontier behind a gap seen at a slant, whose
  // narrowest place is no gap (its fitted "wall" was the tube's side: a line-up point far off).
  std::size_t m = k;
  double m_clear = 1e300;
  std::vector<std::uint32_t> near;
  double run = 0.0;
  for (std::size_t i = k; i < path.size() && run <= 0.6 && maps_->points.any_within(path[i], clear);
       run += i + 1 < path.size() ? (path[i + 1] - path[i]).norm() : 0.0, ++i) {
    // Narrowness by the surfaces seen only: behind a gap the frontier of unknown space (the cone
    // the LiDAR saw through it) is narrower than the opening, and a centre taken there lay 0.2 m
    // behind the wall, its standoff 0.35 m above the gap's axis (gaps10412).
    maps_->points.radius_query(path[i], clear, near);
    for (const std::uint32_t j : near) {
      if (frontier_like(maps_->points.points()[j])) continue;
      if (const double d = (maps_->points.points()[j] - path[i]).norm(); d < m_clear) {
        m_clear = d;
        m = i;
      }
    }
  }
  std::size_t i0 = m, i1 = m;
  for (double len = 0; i0 > 0 && len < 0.3; --i0) len += (path[i0] - path[i0 - 1]).norm();
  for (double len = 0; i1 + 1 < path.size() && len < 0.3; ++i1) len += (path[i1 + 1] - path[i1]).norm();
  Eigen::Vector3d through = path[i1] - path[i0];
  if (through.norm() < 1e-6) return std::nullopt;
  through.normalize();
  const Eigen::Vector3d center = path[m];
  // The wall's normal at the gap: the least-variance direction of the obstacle points around it on
  // the near side (behind a wall that has not been seen through, the points are the unknown
  // space's frontier, which would bend the fit).
  std::vector<std::uint32_t> idx;
  maps_->points.radius_query(center, 0.8, idx);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int count = 0;
  for (std::uint32_t i : idx) {
    const double along = (maps_->points.points()[i] - center).dot(through);
    if (along < -0.4 || along > 0.15 || frontier_like(maps_->points.points()[i])) continue;
    mean += maps_->points.points()[i];
    ++count;
  }
  if (count < 12) return std::nullopt;
  mean /= count;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::uint32_t i : idx) {
    const Eigen::Vector3d q = maps_->points.points()[i];
    const double along = (q - center).dot(through);
    if (along < -0.4 || along > 0.15 || frontier_like(q)) continue;
    cov += (q - mean) * (q - mean).transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const Eigen::Vector3d ev = es.eigenvalues();
  if (!(ev(0) < 0.35 * ev(1))) return std::nullopt;  // not a plane
  Eigen::Vector3d normal = es.eigenvectors().col(0);
  Eigen::Vector3d face = mean;  // a point of the wall's near face
  // Refit on the points within 5 cm of that plane: the wall's face, without the opening's inner
  // edges and the frontier just behind the wall, which tilted the normal (a standoff 0.4 m off the
  // axis, and every pass from it failed: gaps9612).
  {
    Eigen::Vector3d m2 = Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector3d> in;
    for (std::uint32_t i : idx) {
      const Eigen::Vector3d q = maps_->points.points()[i];
      const double along = (q - center).dot(through);
      if (along < -0.4 || along > 0.15 || frontier_like(q) || std::abs((q - mean).dot(normal)) > 0.05) continue;
      in.push_back(q);
      m2 += q;
    }
    if (in.size() >= 12) {
      m2 /= static_cast<double>(in.size());
      Eigen::Matrix3d c2 = Eigen::Matrix3d::Zero();
      for (const Eigen::Vector3d& q : in) c2 += (q - m2) * (q - m2).transpose();
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es2(c2);
      if (es2.eigenvalues()(0) < 0.35 * es2.eigenvalues()(1)) {
        normal = es2.eigenvectors().col(0);
        face = m2;
      }
    }
  }
  if (normal.dot(through) < 0) normal = -normal;
  if (normal.dot(through) < 0.5) return std::nullopt;  // the way through is not across the wall
  // The gap's slab: 5 cm behind the near face. A path through a slot at a slant comes closest to its
  // edges past the wall (a centre 0.14 m behind a 0.1 m wall, the standoff as much too far back).
  const double off = (center - face).dot(normal) - 0.05;
  return gap_axis_at(std::abs(off) > 0.08 ? Eigen::Vector3d(center - off * normal) : center, normal);
}

std::optional<RecedingPlanner::GapAxis> RecedingPlanner::gap_axis_at(const Eigen::Vector3d& center,
                                                                     const Eigen::Vector3d& normal) const {
  if (!maps_ || !(opt_.approach_m > 0)) return std::nullopt;
  // The gap's centre: the centroid of the free cells of the (inflated) high-resolution map in the
  // wall's slab around the narrowest waypoint (the waypoint itself lies anywhere in the opening).
  Eigen::Vector3d gap = center;
  {
    const map::VoxelGrid& g = maps_->hrm;
    const double h = g.resolution();
    const int n = static_cast<int>(std::ceil(0.7 / h));
    const map::Index3 c0 = g.to_index(center);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int cells = 0;
    for (int dz = -n; dz <= n; ++dz)
      for (int dy = -n; dy <= n; ++dy)
        for (int dx = -n; dx <= n; ++dx) {
          const map::Index3 c = c0 + map::Index3(dx, dy, dz);
          if (!g.in_bounds(c) || g.occupied(c)) continue;
          const Eigen::Vector3d q = g.to_center(c);
          if (std::abs((q - center).dot(normal)) > 0.06 || (q - center).norm() > 0.7) continue;
          sum += q;
          ++cells;
        }
    if (cells >= 3) gap = sum / cells;
  }
  // Only a gap whose pass leads on towards the waypoint: an HRS path back through a gap already
  // flown (the demo maze's wall 2) must not make the vehicle line up behind it and fly back through.
  if (has_mission_ && (mission_.waypoints[waypoint_] - gap).dot(normal) <= 0.0) return std::nullopt;
  for (const double f : {1.0, 4.0 / 3.0, 2.0 / 3.0, 5.0 / 3.0}) {
    const Eigen::Vector3d q = gap - f * opt_.approach_m * normal;
    if (admissible_goal(q)) return GapAxis{gap, normal, q};
  }
  return std::nullopt;
}

}  // namespace tn::planner

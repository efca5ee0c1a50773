#include "tn/planner/planner_node.hpp"

#include <algorithm>

#include "tn/core/log.hpp"

namespace tn::planner {

Expected<std::unique_ptr<PlannerNode>> PlannerNode::create(const VehicleConfig& vehicle, const PlannerOptions& planner,
                                                           const RecedingOptions& receding, const Clock& clock,
                                                           std::uint64_t plan_id_base) {
  auto rp = RecedingPlanner::create(vehicle, planner, receding);
  if (!rp) return rp.status();
  return std::unique_ptr<PlannerNode>(new PlannerNode(vehicle, std::move(*rp), clock, plan_id_base));
}

PlannerNode::PlannerNode(const VehicleConfig& vehicle, std::unique_ptr<RecedingPlanner> rp, const Clock& clock,
                         std::uint64_t plan_id_base)
    : vehicle_(vehicle), rp_(std::move(rp)), clock_(clock), id_base_(plan_id_base) {
  rp_->set_clock(&clock_);
}

PlannerNode::~PlannerNode() = default;

NodeStatus PlannerNode::status_of(const RecedingOutcome& o, TimeNs stamp) const {
  NodeStatus s;
  s.state = o.ok ? NodeStatus::State::kSucceeded : NodeStatus::State::kFailed;
  s.plan_id = id_base_ + o.plan_id;
  s.mission_id = mission_id_;
  s.stamp_ns = stamp;
  s.timing_s = o.result.timing_s;
  s.total_s = o.wall_time_s;
  for (const auto& seg : o.result.segments) s.segment_se3.push_back(seg.decision == "SE3");
  if (!o.ok) s.reason = str("[", to_string(o.trigger), "] ", o.reason);
  s.recovery = o.recovery;
  return s;
}

PlannerNodeOutputs PlannerNode::tick(PlannerNodeInputs in, TimeNs now) {
  PlannerNodeOutputs out;
  if (in.mission) {
    if (Status s = rp_->set_mission(*in.mission); s.ok()) {
      mission_id_ = in.mission->id;
      goal_reported_ = false;
      log::info("planner node: mission '", in.mission->name, "' (id ", in.mission->id, ", ",
                in.mission->waypoints.size(), " waypoints)");
    } else {
      last_error_ = s.message();
      log::warn("planner node: ", s.message());
    }
  }
  if (in.odometry) {
    rp_->set_vehicle_state(*in.odometry, in.odometry_stamp_ns);
    have_odom_ = true;
    odom_speed_ = in.odometry->v.norm();
  }
  if (in.map) {
    const bool was_unsafe = rp_->committed_unsafe();
    rp_->set_map(std::move(*in.map), now);
    out.replaced_map = rp_->take_replaced_map();
    ++maps_;
    map_ms_ = rp_->last_map_build_s() * 1e3;
    check_ms_ = rp_->last_safety_check_s() * 1e3;
    if (rp_->committed_unsafe() && !was_unsafe) log::warn("planner node: ", rp_->unsafe_reason());
  }
  // No committed plan (first start or a restart mid-flight): plan only once the vehicle is at rest,
  // since the first plan starts at rest where the vehicle is.
  const bool wait_for_rest = !rp_->has_committed() && have_odom_ && odom_speed_ > rp_->options().stop_speed_mps;
  if (wait_for_rest && !waiting_logged_)
    log::info("planner node: no committed plan and the vehicle moves at ", odom_speed_,
              " m/s: waiting for it to come to rest before the first plan");
  waiting_logged_ |= wait_for_rest;
  if (!wait_for_rest) {
    if (before_step_ && rp_->due(now) != ReplanTrigger::kNone) before_step_(now);
    const RecedingOutcome o = rp_->step(now);
    if (o.attempted) {
      const TimeNs done = clock_.now();
      if (o.ok) {
        NodePlan p;
        p.traj = o.traj;
        p.plan_id = id_base_ + o.plan_id;
        p.start_time_ns = o.start_time_ns;
        p.stamp_ns = done;
        const double limit = rp_->mission().speed_limit_mps;
        p.v_max_mps = limit > 0 ? std::min(vehicle_.v_max_mps, limit) : vehicle_.v_max_mps;
        out.plan = std::move(p);
        ++published_;
      } else {
        ++failures_;
        last_error_ = o.reason;
        log::warn("planner node: plan ", o.plan_id, " (", to_string(o.trigger), ") failed: ", o.reason);
      }
      out.status.push_back(status_of(o, done));
    }
  }
  if (rp_->state() == RecedingState::kGoalReached && !goal_reported_) {
    goal_reported_ = true;
    NodeStatus g;
    g.state = NodeStatus::State::kGoalReached;
    g.plan_id = id_base_ + rp_->committed_plan_id();
    g.mission_id = mission_id_;
    g.stamp_ns = now;
    out.status.push_back(std::move(g));
    log::info("planner node: goal reached");
  }
  return out;
}

std::string PlannerNode::heartbeat_detail() const {
  const RecedingPlanner& rp = *rp_;
  return str(to_string(rp.state()), " plans ", published_, "/", rp.attempts(), " failures ", failures_, " late ",
             rp.late_plans(), " loops ", rp.loops_rejected(), " recoveries ", rp.recoveries(), " off_plan ",
             rp.off_plan_starts(), " maps ", maps_, " map_ms ", map_ms_, " check_ms ", check_ms_, " waypoint ",
             rp.waypoint_index(), " latency_s ", rp.expected_latency_s(), extra_detail_.empty() ? "" : " ",
             extra_detail_, last_error_.empty() ? "" : " last: ", last_error_.substr(0, 160));
}

}  // namespace tn::planner

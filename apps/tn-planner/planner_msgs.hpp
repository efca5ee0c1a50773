#pragma once
// tn-planner's message conversions between tn::planner's types and tn_msgs (tn::transport knows
// no planner types, tn::planner no DDS): the wiring of apps/tn-planner/main.cpp.
#include "tn/core/vehicle.hpp"
#include "tn/planner/planner_node.hpp"
#include "tn/transport/msgs.hpp"
#include "tn/transport/trajectory_msg.hpp"

namespace tn::planner {

inline Mission mission_from_msg(const tn_msgs::Mission& m) {
  Mission out;
  out.name = str("tn/mission #", m.mission_id());
  out.id = m.mission_id();
  for (const auto& w : m.waypoints()) out.waypoints.emplace_back(w.x(), w.y(), w.z());
  out.speed_limit_mps = m.has_speed_limit() ? m.speed_limit_mps() : 0.0;
  return out;
}

/// The tn/trajectory metadata of a plan flown by `vehicle`.
inline transport::TrajectoryMeta plan_meta(const NodePlan& plan, const VehicleConfig& vehicle) {
  transport::TrajectoryMeta meta;
  meta.stamp_ns = plan.stamp_ns;
  meta.plan_id = plan.plan_id;
  meta.start_time_ns = plan.start_time_ns;
  meta.body_radius_m = vehicle.radius_m;
  meta.body_half_height_m = vehicle.half_height_m;
  meta.v_max_mps = plan.v_max_mps;
  meta.a_max_mps2 = vehicle.a_max_mps2;
  meta.j_max_mps3 = vehicle.j_max_mps3;
  return meta;
}

inline const tn_msgs::PlannerStatus& fill_status(const NodeStatus& n, tn_msgs::PlannerStatus& s) {
  using State = NodeStatus::State;
  s.header().stamp_ns(n.stamp_ns);
  s.header().frame_id("world");
  s.plan_id(n.plan_id);
  s.mission_id(n.mission_id);
  s.state(n.state == State::kSucceeded ? tn_msgs::PLANNER_STATE_SUCCEEDED
          : n.state == State::kFailed  ? tn_msgs::PLANNER_STATE_FAILED
                                       : tn_msgs::PLANNER_STATE_GOAL_REACHED);
  auto t = [&](const char* k) {
    const auto it = n.timing_s.find(k);
    return it == n.timing_s.end() ? 0.0 : it->second;
  };
  s.time_lqmt_s(t("lqmt"));
  s.time_search_s(t("search"));
  s.time_corridor_s(t("corridor"));
  s.time_se3_s(t("se3"));
  s.time_r3_s(t("r3"));
  s.time_verify_s(t("verify"));
  s.time_refine_s(t("refine"));
  s.time_total_s(n.total_s);
  s.segment_decisions().clear();
  for (bool se3 : n.segment_se3)
    s.segment_decisions().push_back(se3 ? tn_msgs::SEGMENT_DECISION_SE3 : tn_msgs::SEGMENT_DECISION_R3);
  s.reason(n.reason);
  s.recovery(n.recovery);
  return s;
}

}  // namespace tn::planner

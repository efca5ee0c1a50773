#include "tn/planner/planner.hpp"

namespace tn::planner {

Status PlannerOptions::load(const ConfigNode& node) {
  std::string method_text = to_string(method);
  TN_RETURN_IF_ERROR(node.get("method", method_text, {"mr", "han", "r3"}));
  method = *parse_method(method_text);
  auto sub = [&](const char* key, auto& opts) -> Status {
    auto c = node.child(key);
    if (!c) return c.status();
    return opts.load(*c);
  };
  TN_RETURN_IF_ERROR(sub("map", map));
  TN_RETURN_IF_ERROR(sub("search", search));
  TN_RETURN_IF_ERROR(sub("corridor", corridor));
  TN_RETURN_IF_ERROR(sub("optim_se3", optim_se3));
  TN_RETURN_IF_ERROR(sub("optim_r3", optim_r3));
  TN_RETURN_IF_ERROR(sub("verify", verify));
  TN_RETURN_IF_ERROR(node.get("lqmt.rho", lqmt.rho, Range::OpenClosed(0, 1e12), "m^2/s^8"));
  TN_RETURN_IF_ERROR(node.get("segment_pad", segment_pad_m, Range::Closed(0, 5), "m"));
  TN_RETURN_IF_ERROR(node.get("line_seed_range", line_seed_range_m, Range::Closed(0, 5), "m"));
  TN_RETURN_IF_ERROR(node.get("min_line_seed", min_line_seed_m, Range::Closed(0, 2), "m"));
  TN_RETURN_IF_ERROR(node.get("corridor_margin", corridor_margin_m, Range::Closed(0, 0.2), "m"));
  TN_RETURN_IF_ERROR(node.get("nominal_speed", nominal_speed_mps, Range::Closed(0, 30), "m/s"));
  TN_RETURN_IF_ERROR(node.get("max_leg", max_leg_m, Range::OpenClosed(0, 20), "m"));
  TN_RETURN_IF_ERROR(node.get("se3_approach", se3_approach_m, Range::Closed(0, 5), "m"));
  TN_RETURN_IF_ERROR(node.get("run_up_accel", run_up_accel_mps2, Range::OpenClosed(0, 100), "m/s^2"));
  TN_RETURN_IF_ERROR(node.get("timeout", timeout_s, Range::OpenClosed(0, 3600), "s"));
  TN_RETURN_IF_ERROR(node.get("se3_threads", se3_threads, Range::Closed(0, 64), ""));
  if (node.has("bounds")) {
    Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
    TN_RETURN_IF_ERROR(node.get("bounds.min", lo, Range::Closed(-1e5, 1e5), "m"));
    TN_RETURN_IF_ERROR(node.get("bounds.max", hi, Range::Closed(-1e5, 1e5), "m"));
    if ((hi.array() <= lo.array()).any())
      return InvalidArgument(node.where("bounds"), ": bounds.max must exceed bounds.min on every axis");
    bounds.min = lo;
    bounds.max = hi;
    bounds_set = true;
  }
  return Status::Ok();
}

Expected<PlannerOptions> load_planner_options(const std::string& path) {
  auto root = ConfigNode::load_file(path);
  if (!root) return root.status();
  PlannerOptions o;
  TN_RETURN_IF_ERROR(o.load(*root));
  TN_RETURN_IF_ERROR(root->finish());
  return o;
}

}  // namespace tn::planner

// Options of the Table I comparison methods (tn/planner/baselines.hpp) and the `baselines:` file.
#include <cmath>
#include <filesystem>

#include "tn/core/vehicle.hpp"
#include "tn/planner/baselines.hpp"

namespace tn::planner {
namespace {

const Range kClearance = Range::Closed(0, 1);
const Range kStep = Range::OpenClosed(0, 1);
const Range kSeed = Range::OpenClosed(0, 100);
const Range kFraction = Range::OpenClosed(0, 1);
const Range kBox = Range::OpenClosed(0, 100);

Status check(const char* field, double v, const Range& r) {
  if (std::isfinite(v) && r.contains(v)) return Status::Ok();
  return InvalidArgument("han options: ", field, " = ", v, " is outside ", r.to_string());
}

}  // namespace

optim::OptimOptions HanOptions::han_optim_defaults() {
  optim::OptimOptions o;
  o.default_pieces_per_corridor = 1;  // MinCoPlan_CPU.cpp:117 (gridRes = INFINITY)
  o.samples_per_piece = 48;           // zhangjiajie_params.yaml:13 (QdIntervals)
  o.relative_cost_tolerance = 1e-6;   // zhangjiajie_params.yaml:24 (OptRelTol), se3gcopter_cpu.hpp:1247
  o.gradient_tolerance = 1e-16;       // se3gcopter_cpu.hpp:1245
  o.lbfgs_memory = 64;                // se3gcopter_cpu.hpp:1243 has 128; 64 is our solver's largest
  o.max_iterations = 100000;          // no cap in Han's code; our solver's largest (the timeout bounds it)
  o.max_penalty_escalations = 0;      // one L-BFGS run (se3gcopter_cpu.hpp:1249)
  o.initial_speed_fraction = 1.0;     // durations from distance / min(v_max, 10 m/s), se3gcopter_cpu.hpp:1209
  return o;
}

Status HanOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(node.get("path_clearance", path_clearance_m, kClearance, "m"));
  TN_RETURN_IF_ERROR(node.get("resample_step_cells", resample_step_cells, kStep, ""));
  TN_RETURN_IF_ERROR(node.get("max_seed_length", max_seed_length_m, kSeed, "m"));
  TN_RETURN_IF_ERROR(node.get("next_seed_fraction", next_seed_fraction, kFraction, ""));
  TN_RETURN_IF_ERROR(node.get("box_half_extents", box_half_extents_m, kBox, "m"));
  TN_RETURN_IF_ERROR(node.get("floor_ceiling", floor_ceiling));
  auto o = node.child("optim");
  if (!o) return o.status();
  TN_RETURN_IF_ERROR(optim.load(*o));
  const Status st = validate();
  return st.ok() ? st : st.with_context(node.where());
}

Status HanOptions::validate() const {
  TN_RETURN_IF_ERROR(check("path_clearance", path_clearance_m, kClearance));
  TN_RETURN_IF_ERROR(check("resample_step_cells", resample_step_cells, kStep));
  TN_RETURN_IF_ERROR(check("max_seed_length", max_seed_length_m, kSeed));
  TN_RETURN_IF_ERROR(check("next_seed_fraction", next_seed_fraction, kFraction));
  for (int k = 0; k < 3; ++k) TN_RETURN_IF_ERROR(check("box_half_extents[]", box_half_extents_m[k], kBox));
  return optim.validate().with_context("han.optim");
}

Status LiuOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(node.get("control", control, {"jerk", "snap"}));
  TN_RETURN_IF_ERROR(node.get("smooth_jerk", smooth_jerk));
  TN_RETURN_IF_ERROR(node.get("dt", dt_s, Range::OpenClosed(0, 2), "s"));
  TN_RETURN_IF_ERROR(node.get("u_max", u_max, Range::OpenClosed(0, 10000), ""));
  TN_RETURN_IF_ERROR(node.get("u_max_z", u_max_z, Range::OpenClosed(0, 10000), ""));
  TN_RETURN_IF_ERROR(node.get("levels", levels, Range::Closed(1, 5)));
  TN_RETURN_IF_ERROR(node.get("w", w, Range::OpenClosed(0, 1e9), ""));
  TN_RETURN_IF_ERROR(node.get("epsilon", epsilon, Range::Closed(1, 10), ""));
  TN_RETURN_IF_ERROR(node.get("goal_tolerance", goal_tolerance_m, Range::OpenClosed(0, 10), "m"));
  TN_RETURN_IF_ERROR(node.get("goal_speed_tolerance", goal_speed_tolerance_mps, Range::OpenClosed(0, 30), "m/s"));
  TN_RETURN_IF_ERROR(node.get("max_closing", max_closing_s, Range::OpenClosed(0, 60), "s"));
  TN_RETURN_IF_ERROR(node.get("check_step", check_step_m, Range::OpenClosed(0, 1), "m"));
  TN_RETURN_IF_ERROR(node.get("max_expansions_2d", max_expansions_2d, Range::Closed(0, 1e8)));
  TN_RETURN_IF_ERROR(node.get("use_3d_fallback", use_3d_fallback));
  TN_RETURN_IF_ERROR(node.get("max_expansions_3d", max_expansions_3d, Range::Closed(1, 1e8)));
  const Status st = validate();
  return st.ok() ? st : st.with_context(node.where());
}

Status LiuOptions::validate() const {
  if (control != "jerk" && control != "snap")
    return InvalidArgument("liu options: control '", control, "' is not jerk or snap");
  const std::pair<const char*, std::pair<double, Range>> checks[] = {
      {"dt", {dt_s, Range::OpenClosed(0, 2)}},
      {"u_max", {u_max, Range::OpenClosed(0, 10000)}},
      {"u_max_z", {u_max_z, Range::OpenClosed(0, 10000)}},
      {"levels", {levels, Range::Closed(1, 5)}},
      {"w", {w, Range::OpenClosed(0, 1e9)}},
      {"epsilon", {epsilon, Range::Closed(1, 10)}},
      {"goal_tolerance", {goal_tolerance_m, Range::OpenClosed(0, 10)}},
      {"goal_speed_tolerance", {goal_speed_tolerance_mps, Range::OpenClosed(0, 30)}},
      {"max_closing", {max_closing_s, Range::OpenClosed(0, 60)}},
      {"check_step", {check_step_m, Range::OpenClosed(0, 1)}},
      {"max_expansions_2d", {max_expansions_2d, Range::Closed(0, 1e8)}},
      {"max_expansions_3d", {max_expansions_3d, Range::Closed(1, 1e8)}}};
  for (const auto& [name, vr] : checks)
    if (!std::isfinite(vr.first) || !vr.second.contains(vr.first))
      return InvalidArgument("liu options: ", name, " = ", vr.first, " is outside ", vr.second.to_string());
  return Status::Ok();
}

Status BaselineOptions::load_from(const ConfigNode& planner_node) {
  std::string file;
  TN_RETURN_IF_ERROR(planner_node.get("baselines", file));
  if (file.empty()) return validate();
  // Relative: next to the planner config, else in the repository's (installed) config/ directory
  // (a planner config copied elsewhere, e.g. by a test, still finds the baselines' settings).
  std::filesystem::path p(file);
  if (p.is_relative()) {
    std::error_code ec;
    const std::filesystem::path beside = std::filesystem::path(planner_node.file()).parent_path() / p;
    const std::string in_repo = find_repo_file("config/" + file);
    p = std::filesystem::exists(beside, ec) || in_repo.empty() ? beside : std::filesystem::path(in_repo);
  }
  auto root = ConfigNode::load_file(p.string());
  if (!root) return root.status().with_context(planner_node.where("baselines"));
  auto h = root->child("han");
  if (!h) return h.status();
  TN_RETURN_IF_ERROR(han.load(*h));
  auto l = root->child("liu");
  if (!l) return l.status();
  TN_RETURN_IF_ERROR(liu.load(*l));
  TN_RETURN_IF_ERROR(root->finish());
  return validate();
}

Status BaselineOptions::validate() const {
  TN_RETURN_IF_ERROR(han.validate());
  return liu.validate();
}

}  // namespace tn::planner

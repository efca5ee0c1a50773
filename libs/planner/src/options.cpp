#include <cmath>

#include "tn/planner/planner.hpp"

namespace tn::planner {
namespace {

// Each bound once: load() passes them to the config reader, validate() checks them.
const Range kPad = Range::Closed(0, 5);
const Range kWindowRetries = Range::Closed(0, 10);
const Range kWindowGrowth = Range::Closed(1, 100);
const Range kSeedRange = Range::Closed(0, 5);
const Range kMinSeed = Range::Closed(0, 2);
const Range kCorridorMargin = Range::Closed(0, 0.2);
const Range kNominalSpeed = Range::Closed(0, 30);
const Range kApproach = Range::Closed(0, 5);
const Range kRunUp = Range::OpenClosed(0, 100);
const Range kPieces = Range::Closed(1, 8);
const Range kEndScale = Range::Closed(1e-3, 1e6);
const Range kSeedLength = Range::Closed(0.05, 5);
const Range kLeg = Range::OpenClosed(0, 20);
const Range kTimeout = Range::OpenClosed(0, 3600);
const Range kThreads = Range::Closed(0, 64);
const Range kProgressTol = Range::Closed(0, 1);
constexpr std::size_t kMaxRungs = 8;

Status check(const char* field, double v, const Range& r, const char* unit = "") {
  if (std::isfinite(v) && r.contains(v)) return Status::Ok();
  return InvalidArgument("planner options: ", field, " = ", v, " is outside ", r.to_string(), *unit ? " " : "", unit);
}

}  // namespace

Status PlannerOptions::load(const ConfigNode& node) {
  std::string method_text = to_string(method);
  TN_RETURN_IF_ERROR(node.get("method", method_text, {"mr", "han", "r3", "liu"}));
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
  TN_RETURN_IF_ERROR(sub("optim_refine", optim_refine));
  TN_RETURN_IF_ERROR(sub("verify", verify));
  TN_RETURN_IF_ERROR(node.get("lqmt.rho", lqmt.rho, Range::OpenClosed(0, 1e12), "m^2/s^8"));
  TN_RETURN_IF_ERROR(node.get("segment_pad", segment_pad_m, kPad, "m"));
  TN_RETURN_IF_ERROR(node.get("search_window_retries", search_window_retries, kWindowRetries));
  TN_RETURN_IF_ERROR(node.get("search_window_growth", search_window_growth, kWindowGrowth, ""));
  TN_RETURN_IF_ERROR(node.get("line_seed_range", line_seed_range_m, kSeedRange, "m"));
  TN_RETURN_IF_ERROR(node.get("min_line_seed", min_line_seed_m, kMinSeed, "m"));
  TN_RETURN_IF_ERROR(node.get("corridor_margin", corridor_margin_m, kCorridorMargin, "m"));
  TN_RETURN_IF_ERROR(node.get("nominal_speed", nominal_speed_mps, kNominalSpeed, "m/s"));
  TN_RETURN_IF_ERROR(node.get("max_leg", max_leg_m, kLeg, "m"));
  TN_RETURN_IF_ERROR(node.get("se3_approach", se3_approach_m, kApproach, "m"));
  TN_RETURN_IF_ERROR(node.get("run_up_accel", run_up_accel_mps2, kRunUp, "m/s^2"));
  TN_RETURN_IF_ERROR(node.get("timeout", timeout_s, kTimeout, "s"));
  TN_RETURN_IF_ERROR(node.get("se3_threads", se3_threads, kThreads, ""));
  TN_RETURN_IF_ERROR(node.get("se3_seed_lengths", se3_seed_lengths, kSeedLength, "m"));
  TN_RETURN_IF_ERROR(node.get("se3_blocked_seed", se3_blocked_seed));
  TN_RETURN_IF_ERROR(node.get("refine", refine));
  TN_RETURN_IF_ERROR(node.get("block_progress", block_progress));
  TN_RETURN_IF_ERROR(node.get("progress_tolerance", progress_tolerance_m, kProgressTol, "m"));
  TN_RETURN_IF_ERROR(baselines.load_from(node));
  if (node.has("se3_attempts")) {
    auto seq = node.sequence("se3_attempts");
    if (!seq) return seq.status();
    if (seq->empty() || seq->size() > kMaxRungs)
      return InvalidArgument(node.where("se3_attempts"), ": se3_attempts needs 1 to ", kMaxRungs, " entries");
    se3_attempts.clear();
    for (const ConfigNode& e : *seq) {
      Se3Attempt a;
      TN_RETURN_IF_ERROR(e.get("pieces", a.pieces_per_corridor, kPieces));
      TN_RETURN_IF_ERROR(e.get("end_weight_scale", a.end_weight_scale, kEndScale, ""));
      se3_attempts.push_back(a);
    }
  }
  if (node.has("r3_attempts")) {
    auto seq = node.sequence("r3_attempts");
    if (!seq) return seq.status();
    if (seq->empty() || seq->size() > kMaxRungs)
      return InvalidArgument(node.where("r3_attempts"), ": r3_attempts needs 1 to ", kMaxRungs, " entries");
    r3_attempts.clear();
    for (const ConfigNode& e : *seq) {
      R3Attempt a;
      TN_RETURN_IF_ERROR(e.get("max_leg", a.max_leg_m, kLeg, "m"));
      TN_RETURN_IF_ERROR(e.get("pieces", a.pieces_per_leg, kPieces));
      r3_attempts.push_back(a);
    }
  }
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
  const Status st = validate();
  return st.ok() ? st : st.with_context(node.where());
}

Status PlannerOptions::validate() const {
  TN_RETURN_IF_ERROR(search.validate().with_context("search"));
  TN_RETURN_IF_ERROR(corridor.validate().with_context("corridor"));
  TN_RETURN_IF_ERROR(optim_se3.validate().with_context("optim_se3"));
  TN_RETURN_IF_ERROR(optim_r3.validate().with_context("optim_r3"));
  TN_RETURN_IF_ERROR(optim_refine.validate().with_context("optim_refine"));
  TN_RETURN_IF_ERROR(baselines.validate().with_context("baselines"));
  TN_RETURN_IF_ERROR(check("segment_pad", segment_pad_m, kPad, "m"));
  TN_RETURN_IF_ERROR(check("search_window_retries", search_window_retries, kWindowRetries));
  TN_RETURN_IF_ERROR(check("search_window_growth", search_window_growth, kWindowGrowth));
  TN_RETURN_IF_ERROR(check("line_seed_range", line_seed_range_m, kSeedRange, "m"));
  TN_RETURN_IF_ERROR(check("min_line_seed", min_line_seed_m, kMinSeed, "m"));
  TN_RETURN_IF_ERROR(check("corridor_margin", corridor_margin_m, kCorridorMargin, "m"));
  TN_RETURN_IF_ERROR(check("nominal_speed", nominal_speed_mps, kNominalSpeed, "m/s"));
  TN_RETURN_IF_ERROR(check("max_leg", max_leg_m, kLeg, "m"));
  TN_RETURN_IF_ERROR(check("se3_approach", se3_approach_m, kApproach, "m"));
  TN_RETURN_IF_ERROR(check("run_up_accel", run_up_accel_mps2, kRunUp, "m/s^2"));
  TN_RETURN_IF_ERROR(check("timeout", timeout_s, kTimeout, "s"));
  TN_RETURN_IF_ERROR(check("se3_threads", se3_threads, kThreads));
  TN_RETURN_IF_ERROR(check("progress_tolerance", progress_tolerance_m, kProgressTol, "m"));
  if (se3_attempts.empty() || se3_attempts.size() > kMaxRungs)
    return InvalidArgument("planner options: se3_attempts needs 1 to ", kMaxRungs, " entries");
  for (const Se3Attempt& a : se3_attempts) {
    TN_RETURN_IF_ERROR(check("se3_attempts[].pieces", a.pieces_per_corridor, kPieces));
    TN_RETURN_IF_ERROR(check("se3_attempts[].end_weight_scale", a.end_weight_scale, kEndScale));
  }
  if (se3_seed_lengths.size() > kMaxRungs)
    return InvalidArgument("planner options: se3_seed_lengths has more than ", kMaxRungs, " entries");
  for (double l : se3_seed_lengths) TN_RETURN_IF_ERROR(check("se3_seed_lengths[]", l, kSeedLength, "m"));
  if (r3_attempts.empty() || r3_attempts.size() > kMaxRungs)
    return InvalidArgument("planner options: r3_attempts needs 1 to ", kMaxRungs, " entries");
  for (const R3Attempt& a : r3_attempts) {
    TN_RETURN_IF_ERROR(check("r3_attempts[].max_leg", a.max_leg_m, kLeg, "m"));
    TN_RETURN_IF_ERROR(check("r3_attempts[].pieces", a.pieces_per_leg, kPieces));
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

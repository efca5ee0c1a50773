#include "tn/planner/planner.hpp"

namespace tn::planner {
Status PlannerOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(fields::load(*this, node));
  TN_RETURN_IF_ERROR(baselines.load_from(node));  // `baselines: FILE` (Han's and Liu's settings)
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
  TN_RETURN_IF_ERROR(fields::check(*this, "").with_context("planner options"));
  TN_RETURN_IF_ERROR(optim_se3.validate().with_context("optim_se3"));  // what is not a key
  TN_RETURN_IF_ERROR(optim_r3.validate().with_context("optim_r3"));
  TN_RETURN_IF_ERROR(optim_refine.validate().with_context("optim_refine"));
  TN_RETURN_IF_ERROR(baselines.validate().with_context("baselines"));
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

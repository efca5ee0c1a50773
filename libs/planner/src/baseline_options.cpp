// Options of the Table I comparison methods (tn/planner/baselines.hpp) and the `baselines:` file.
#include <filesystem>

#include "tn/core/vehicle.hpp"
#include "tn/planner/baselines.hpp"

namespace tn::planner {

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
  TN_RETURN_IF_ERROR(fields::load(*this, node));
  const Status st = validate();
  return st.ok() ? st : st.with_context(node.where());
}

Status HanOptions::validate() const {
  TN_RETURN_IF_ERROR(fields::check(*this, "han"));
  return optim.validate().with_context("han.optim");  // what is not a key
}

Status LiuOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(fields::load(*this, node));
  const Status st = validate();
  return st.ok() ? st : st.with_context(node.where());
}

Status LiuOptions::validate() const { return fields::check(*this, "liu"); }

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

#include "tn/search/options.hpp"

#include <cmath>
#include <string>

namespace tn::search {

const char* to_string(SearchMode m) {
  switch (m) {
    case SearchMode::kParallel:
      return "parallel";
    case SearchMode::kInterleaved:
      return "interleaved";
  }
  return "?";
}

namespace {
constexpr double kMaxBudget = 2e9;
}

Status SearchOptions::load(const ConfigNode& node) {
  auto get_budget = [&](const char* key, std::int64_t& out) -> Status {
    double v = static_cast<double>(out);
    TN_RETURN_IF_ERROR(node.get(key, v, Range::Closed(1, kMaxBudget), "expansions"));
    if (v != std::floor(v)) return InvalidArgument(node.where(key), ": ", key, " = ", v, " must be an integer");
    out = static_cast<std::int64_t>(v);
    return Status::Ok();
  };
  TN_RETURN_IF_ERROR(get_budget("lrs_max_expansions", lrs_max_expansions));
  TN_RETURN_IF_ERROR(get_budget("hrs_max_expansions", hrs_max_expansions));
  TN_RETURN_IF_ERROR(node.get("window_margin", window_margin_m, Range::Closed(0, 100), "m"));
  TN_RETURN_IF_ERROR(node.get("batch_expansions", batch_expansions, Range::Closed(1, 1e7), "expansions"));
  std::string m = to_string(mode);
  TN_RETURN_IF_ERROR(node.get("mode", m, {"parallel", "interleaved"}));
  mode = m == "parallel" ? SearchMode::kParallel : SearchMode::kInterleaved;
  TN_RETURN_IF_ERROR(node.get("wall_cap", wall_cap_s, Range::OpenClosed(0, 600), "s"));
  TN_RETURN_IF_ERROR(node.get("hrs_expansion_weight", hrs_expansion_weight, Range::OpenClosed(0, 1000), ""));
  TN_RETURN_IF_ERROR(node.get("persistent_workers", persistent_workers));
  return validate();
}

Status SearchOptions::validate() const {
  if (lrs_max_expansions < 1 || static_cast<double>(lrs_max_expansions) > kMaxBudget) {
    return InvalidArgument("SearchOptions.lrs_max_expansions = ", lrs_max_expansions, " is outside [1, 2e9]");
  }
  if (hrs_max_expansions < 1 || static_cast<double>(hrs_max_expansions) > kMaxBudget) {
    return InvalidArgument("SearchOptions.hrs_max_expansions = ", hrs_max_expansions, " is outside [1, 2e9]");
  }
  if (!(window_margin_m >= 0 && window_margin_m <= 100)) {
    return InvalidArgument("SearchOptions.window_margin_m = ", window_margin_m, " is outside [0, 100] m");
  }
  if (batch_expansions < 1 || batch_expansions > 10'000'000) {
    return InvalidArgument("SearchOptions.batch_expansions = ", batch_expansions, " is outside [1, 1e7]");
  }
  if (!(wall_cap_s > 0 && wall_cap_s <= 600)) {
    return InvalidArgument("SearchOptions.wall_cap_s = ", wall_cap_s, " is outside (0, 600] s");
  }
  if (!(hrs_expansion_weight > 0 && hrs_expansion_weight <= 1000)) {
    return InvalidArgument("SearchOptions.hrs_expansion_weight = ", hrs_expansion_weight, " is outside (0, 1000]");
  }
  return Status::Ok();
}

}  // namespace tn::search

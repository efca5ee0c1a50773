#include "tn/search/options.hpp"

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

Status SearchOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(fields::load(*this, node));
  return validate();
}

Status SearchOptions::validate() const { return fields::check(*this, "SearchOptions"); }

}  // namespace tn::search

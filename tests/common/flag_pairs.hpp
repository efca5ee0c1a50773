#pragma once
// Command lines of the test helper programs (fault_inject, ops_probe_pub): `--flag value` pairs,
// the DDS participant's --profile FILE and --domain D handled here.
#include <cstdlib>
#include <string>

namespace tn::test {

/// Walks argv as `--flag value` pairs: --profile and --domain set `participant.profile_file` and
/// `.domain_id`; any other pair goes to take(flag, value), which returns false for a flag it does not
/// know. Returns "" or the error ("flag --x needs a value", "unknown flag --x").
template <class ParticipantOptions, class Take>
std::string parse_flag_pairs(int argc, char** argv, ParticipantOptions& participant, Take take) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return "flag " + a + " needs a value";
    const std::string v = argv[++i];
    if (a == "--profile")
      participant.profile_file = v;
    else if (a == "--domain")
      participant.domain_id = std::atoi(v.c_str());
    else if (!take(a, v))
      return "unknown flag " + a;
  }
  return "";
}

}  // namespace tn::test

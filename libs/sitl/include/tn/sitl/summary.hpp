#pragma once
// The files a flight leaves: truth.csv, plans.csv, status.csv and the summary JSON (summary.json
// and the `FLY {...}` line), written with tn::json's escaper in one fixed key order.
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "tn/core/status.hpp"
#include "tn/sitl/faults.hpp"
#include "tn/sitl/observation.hpp"
#include "tn/sitl/score.hpp"

namespace tn::sitl {

/// What the run itself did (processes, stop reason), beside the score.
struct RunFacts {
  std::string stop;                       ///< Why the flight stopped ("goal reached", "timeout after ...", ...).
  double wall_time_s = 0;                 ///< Since the processes were started [s].
  int load = 0;                           ///< Busy processes beside the daemons (--load).
  std::map<std::string, int> exit_codes;  ///< Per process, tn-record included.
  std::vector<std::pair<std::string, std::vector<int>>> pids;  ///< Per daemon in start order, every instance.
  std::set<std::string> shm_files;         ///< /dev/shm files the running daemons owned before stopping.
  std::set<std::string> shm_files_killed;  ///< Owned by instances SIGKILLed by a fault.
  std::vector<FaultEvent> faults;
};

/// truth.csv: t, ground truth p and v, the reference p, in_gap.
Status write_truth_csv(const std::filesystem::path& path, const std::vector<TrackedSample>& samples);
/// plans.csv: every plan (in the given order) sampled every 0.05 s and at its end: plan_id, t, x, y, z.
Status write_plans_csv(const std::filesystem::path& path, const std::vector<Plan>& plans);
/// status.csv: every tn/planner/status with its stage times [s] (commas and newlines of the reason replaced).
Status write_status_csv(const std::filesystem::path& path, const std::vector<StatusRow>& status);

/// The summary, one line of JSON: "reached", "contacts", "gap_rms_error_m", ... "faults" (`tn fly --help`).
std::string summary_json(const FlightScore& score, const Observation& obs, const RunFacts& run);

/// `x` with `prec` decimals, "null" when not finite (the summary's and status.csv's numbers).
std::string fixed(double x, int prec = 4);

}  // namespace tn::sitl

#pragma once
// One SITL flight: the entry point of tn::sitl (`tn fly` is its arguments around fly()).
// Starts tn-driver, tn-mapper, tn-planner and then tn-tracker as processes (the tracker's first
// command starts the sim clock), optionally `tn record` first; watches the bus; injects the fault
// schedule; stops everything at the goal, on the timeout, when a daemon exits or on a signal; then
// writes the logs, truth.csv, plans.csv, status.csv and summary.json into the output directory and
// prints `FLY {...}` as the last stdout line.
#include <Eigen/Core>
#include <atomic>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "tn/core/status.hpp"
#include "tn/map/world.hpp"
#include "tn/sitl/faults.hpp"

namespace tn::sitl {

/// Set from a signal handler (SIGINT/SIGTERM) to stop a flight; the flight then stops its daemons
/// and writes its summary as on any other stop.
struct StopRequest {
  std::atomic<int> signal{0};  ///< The signal number; 0: none.
  std::atomic<int> pid{0};     ///< Who sent it.
};

/// The config file of each daemon.
struct DaemonConfigs {
  std::string driver, mapper, tracker, planner_node, planner;
};

struct FlyOptions {
  std::string world_mesh;                         ///< STL of the world, for the simulator (required).
  std::optional<map::WorldInfo> world;            ///< Its YAML (start, goal, bounds, gaps), if there is one.
  std::string mission_path;                       ///< Mission file for tn-planner (required).
  std::optional<Eigen::Vector3d> start;           ///< Start position [m]; none: the driver's own.
  std::filesystem::path out_dir = "/tmp/tn-fly";  ///< Logs, CSVs and summary.json (created by the caller).
  std::string rate_factor;                        ///< tn-driver --rate-factor (sim s per wall s); "": its config's.
  double timeout_s = 120.0;                       ///< Give up after this many sim seconds of flight, > 0.
  double gap_band_m = 0.5;                        ///< Half-width of a gap's zone around its wall plane [m], > 0.
  DaemonConfigs configs;
  /// The executables by daemon name: tn-driver, tn-mapper, tn-planner, tn-tracker (all required).
  std::map<std::string, std::string> executables;
  std::string tn_executable;          ///< The `tn` that runs `tn record` (with record_path).
  int domain_id = 0;                  ///< DDS domain, [0, 232]; the daemons get it via $TN_DDS_DOMAIN.
  std::vector<FaultSpec> faults;      ///< Schedule (parse_fault_schedule); empty: none.
  int load = 0;                       ///< Busy processes beside the daemons, [0, 64].
  std::string record_path;            ///< MCAP file of the whole flight; "": no recording.
  bool quiet = false;                 ///< No progress lines (the FLY line is always printed).
  const StopRequest* stop = nullptr;  ///< Polled every cycle; null: only the flight's own stops.
};

struct FlyResult {
  std::string summary;  ///< The summary JSON (also in summary.json and the FLY line).
  /// Goal reached without contact and every process exited with 0 (`tn fly`'s exit 0).
  bool success = false;
};

/// Flies one mission. An error is bad input found on the way (the driver config's LiDAR mount,
/// the DDS participant, `tn record` not starting); a flight that went wrong is a result.
Expected<FlyResult> fly(const FlyOptions& options);

}  // namespace tn::sitl

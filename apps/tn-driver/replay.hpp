#pragma once
// tn-driver's backend replay: plays the driver's topics of an MCAP recording (`tn record`,
// `tn fly --record`) in file order, paced by their sim stamps at rate_factor (tn/clock re-stamped
// with the replay's rate; every other sample's bytes exactly as recorded), then exits 0.
// Streaming: one chunk in memory at a time. At exit one line on stdout:
//   REPLAY {"samples": N, "published": N, "lidar": N, "odometry": N, "topics": {...}}
#include "tn/node/app.hpp"
#include "tn/sim/driver_core.hpp"

namespace tn::driver {

/// The backend's whole run inside `app` (parsed, config loaded, not started); the exit code.
int run_replay(node::App& app, const sim::DriverOptions& options);

}  // namespace tn::driver

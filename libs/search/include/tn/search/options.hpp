#pragma once
// Options of the multi-resolution search (tn::search::MrSearch), loadable from YAML.
//
//   search:
//     lrs_max_expansions: 200000   # [1, 2e9]
//     hrs_max_expansions: 2000000  # [1, 2e9]
//     window_margin: 1.0           # [m], [0, 100]
//     batch_expansions: 256        # [1, 1e7]
//     mode: parallel               # parallel | interleaved
//     wall_cap: 1.0                # [s], (0, 600]
//     hrs_expansion_weight: 1.0    # (0, 1000]
//     persistent_workers: true

#include <cstdint>

#include "tn/core/config.hpp"
#include "tn/core/status.hpp"

namespace tn::search {

enum class SearchMode {
  /// Paper Sec. IV-B: the LRS and the HRS run in two threads; the first to reach its goal (wall
  /// time) decides. Not deterministic in who wins when both can succeed.
  kParallel,
  /// One thread, deterministic: both searches advance in lock-step slices of "virtual time"
  /// (expansions × per-expansion weight), and the one with the smaller virtual finish time wins
  /// (ties: the LRS). See MrSearch for the exact rule.
  kInterleaved,
};

const char* to_string(SearchMode m);

struct SearchOptions {
  /// Node-expansion budget of the low-resolution search (LRM, cell = r), [1, 2e9].
  std::int64_t lrs_max_expansions = 200'000;
  /// Node-expansion budget of the high-resolution search (HRM, cell = h), [1, 2e9].
  std::int64_t hrs_max_expansions = 2'000'000;
  /// Each search is restricted to the axis-aligned box around start and goal grown by this much
  /// on every side [m], [0, 100]. Cells outside the window count as blocked.
  double window_margin_m = 1.0;
  /// Expansions per batch [1, 1e7]: a parallel search checks its stop flags (cancel, suspend, wall
  /// cap) between batches; in interleaved mode it is the slice length in LRS-expansion units.
  int batch_expansions = 256;
  SearchMode mode = SearchMode::kParallel;
  /// Safety net only [s], (0, 600]: a search still running after this much wall time since the
  /// start of MrSearch::search() (or of wake_lrs()) stops. Budgets are the deterministic limit.
  double wall_cap_s = 1.0;
  /// Interleaved mode: virtual time of one HRS expansion relative to one LRS expansion, (0, 1000].
  /// 1 models equal per-expansion cost (both expand 26 neighbours; measured in bench_search).
  double hrs_expansion_weight = 1.0;
  /// Parallel mode: true keeps a pair of worker threads alive between calls (cheaper to start, see
  /// bench_search); false starts two std::threads per call.
  bool persistent_workers = true;

  /// Reads the keys above from `node` (all optional; absent keys keep their defaults).
  Status load(const ConfigNode& node);
  /// Checks every bound; the message names the field.
  Status validate() const;
};

}  // namespace tn::search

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
#include "tn/core/fields.hpp"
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

  /// The one list of keys, bounds and units (tn/core/fields.hpp): load, validate and docs.
  template <typename Fields>
  void fields(Fields& f) {
    const Range budget = Range::Closed(1, 2e9);
    f("lrs_max_expansions", lrs_max_expansions, budget, "expansions", "node-expansion budget of the LRS (cell r)");
    f("hrs_max_expansions", hrs_max_expansions, budget, "expansions", "node-expansion budget of the HRS (cell h)");
    f("window_margin", window_margin_m, Range::Closed(0, 100), "m",
      "each search is restricted to the box around start and goal grown by this much");
    f("batch_expansions", batch_expansions, Range::Closed(1, 1e7), "expansions",
      "expansions between stop-flag checks (interleaved: the slice length)");
    f.choice("mode", mode, {{"parallel", SearchMode::kParallel}, {"interleaved", SearchMode::kInterleaved}},
             "parallel: LRS and HRS race in two threads (the paper); interleaved: one thread, deterministic");
    f("wall_cap", wall_cap_s, Range::OpenClosed(0, 600), "s", "safety net: a search running this long stops");
    f("hrs_expansion_weight", hrs_expansion_weight, Range::OpenClosed(0, 1000), "",
      "interleaved mode: virtual time of one HRS expansion per LRS expansion");
    f("persistent_workers", persistent_workers, "parallel mode: keep the two worker threads between calls");
  }
  /// Reads the keys of `fields` (all optional; absent keys keep their defaults), then validate().
  Status load(const ConfigNode& node);
  /// Checks every bound; the message names the field.
  Status validate() const;
};

}  // namespace tn::search

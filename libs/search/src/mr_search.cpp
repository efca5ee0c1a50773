#include "tn/search/mr_search.hpp"

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <thread>

#include "tn/core/clock.hpp"

namespace tn::search {

const char* to_string(Winner w) {
  switch (w) {
    case Winner::kNone:
      return "none";
    case Winner::kLRS:
      return "LRS";
    case Winner::kHRS:
      return "HRS";
  }
  return "?";
}

const char* to_string(Outcome o) {
  switch (o) {
    case Outcome::kNotRun:
      return "not run";
    case Outcome::kFound:
      return "found";
    case Outcome::kFailed:
      return "failed";
    case Outcome::kCancelled:
      return "cancelled";
    case Outcome::kSuspended:
      return "suspended";
    case Outcome::kWallCap:
      return "stopped by the wall-clock cap";
  }
  return "?";
}

// State shared by the two searches of one parallel run, and the optional persistent worker pair.
struct MrSearch::Workers {
  std::atomic<int> winner{0};  // 0 none, 1 LRS, 2 HRS
  std::atomic<bool> stop[2] = {false, false};
  Stopwatch clock;  // reset at the start of each run; read-only while the workers run

  // Persistent workers.
  std::mutex mu;
  std::condition_variable cv_start, cv_done;
  std::uint64_t job = 0;
  int done = 0;
  bool quit = false;
  std::thread threads[2];
  bool started = false;

  void start_threads(MrSearch* self) {
    if (started) return;
    started = true;
    for (int i = 0; i < 2; ++i) {
      threads[i] = std::thread([this, self, i] {
        std::uint64_t seen = 0;
        for (;;) {
          {
            std::unique_lock<std::mutex> lk(mu);
            cv_start.wait(lk, [&] { return quit || job != seen; });
            if (quit) return;
            seen = job;
          }
          self->worker_body(i);
          {
            std::lock_guard<std::mutex> lk(mu);
            ++done;
          }
          cv_done.notify_one();
        }
      });
    }
  }
  void run_persistent() {
    {
      std::lock_guard<std::mutex> lk(mu);
      done = 0;
      ++job;
    }
    cv_start.notify_all();
    std::unique_lock<std::mutex> lk(mu);
    cv_done.wait(lk, [&] { return done == 2; });
  }
  void stop_threads() {
    if (!started) return;
    {
      std::lock_guard<std::mutex> lk(mu);
      quit = true;
    }
    cv_start.notify_all();
    for (auto& t : threads) t.join();
    started = false;
  }
  ~Workers() { stop_threads(); }
};

MrSearch::MrSearch(const SearchOptions& options) : opts_(options), workers_(std::make_unique<Workers>()) {}

MrSearch::~MrSearch() { workers_->stop_threads(); }

Status MrSearch::set_options(const SearchOptions& options) {
  TN_RETURN_IF_ERROR(options.validate());
  if (!options.persistent_workers) workers_->stop_threads();
  opts_ = options;
  return Status::Ok();
}

void MrSearch::reserve(std::size_t lrs_window_cells, std::size_t hrs_window_cells) {
  lrs_.reserve(lrs_window_cells);
  hrs_.reserve(hrs_window_cells);
}

IndexBox MrSearch::window_for(const map::VoxelGrid& grid, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                              double margin_m) {
  const Eigen::Vector3d m = Eigen::Vector3d::Constant(margin_m);
  IndexBox w;
  w.lo = grid.to_index(a.cwiseMin(b) - m);
  w.hi = grid.to_index(a.cwiseMax(b) + m);
  return w.clipped_to(grid);
}

namespace {

SearchReport report_of(const AStar& s, Outcome out, double time_s) {
  SearchReport r;
  r.outcome = out;
  r.reason = s.fail_reason();
  r.message = s.message();
  r.expanded = s.expanded();
  r.time_s = time_s;
  r.cost_m = s.state() == SearchState::kFound ? s.cost() : 0.0;
  return r;
}

Outcome final_outcome(const AStar& s) {
  switch (s.state()) {
    case SearchState::kFound:
      return Outcome::kFound;
    case SearchState::kFailed:
      return Outcome::kFailed;
    default:
      return Outcome::kNotRun;
  }
}

}  // namespace

Expected<MrDecision> MrSearch::search(const map::VoxelGrid& hrm, const map::VoxelGrid& lrm,
                                      const Eigen::Vector3d& start, const Eigen::Vector3d& goal) {
  searched_ = false;
  lrm_ = nullptr;
  lrs_report_ = {};
  hrs_report_ = {};
  if (hrm.empty()) return InvalidArgument("MrSearch::search: the high-resolution map is empty");
  if (lrm.empty()) return InvalidArgument("MrSearch::search: the low-resolution map is empty");
  if (!start.allFinite() || !goal.allFinite()) {
    return InvalidArgument("MrSearch::search: start (", start.transpose(), ") or goal (", goal.transpose(),
                           ") is not finite");
  }
  Stopwatch total;
  TN_RETURN_IF_ERROR(lrs_.start(lrm, lrm.to_index(start), lrm.to_index(goal),
                                window_for(lrm, start, goal, opts_.window_margin_m),
                                SearchBudget{opts_.lrs_max_expansions})
                         .with_context("MrSearch LRS (low-resolution map)"));
  TN_RETURN_IF_ERROR(hrs_.start(hrm, hrm.to_index(start), hrm.to_index(goal),
                                window_for(hrm, start, goal, opts_.window_margin_m),
                                SearchBudget{opts_.hrs_max_expansions})
                         .with_context("MrSearch HRS (high-resolution map)"));
  lrm_ = &lrm;
  searched_ = true;

  MrDecision d;
  if (opts_.mode == SearchMode::kParallel) {
    run_parallel(d);
  } else {
    run_interleaved(d);
  }
  d.lrs = lrs_report_;
  d.hrs = hrs_report_;
  if (d.winner == Winner::kLRS || d.winner == Winner::kHRS) {
    const AStar& w = d.winner == Winner::kLRS ? lrs_ : hrs_;
    d.path = w.path_points();
    d.path_cells = w.path();
    d.cost_m = w.cost();
  } else {
    d.reason = str("no path at either resolution: LRS ", to_string(lrs_report_.outcome), " (", lrs_report_.message,
                   "); HRS ", to_string(hrs_report_.outcome), " (", hrs_report_.message, ")");
  }
  d.total_time_s = total.elapsed_s();
  return d;
}

void MrSearch::worker_body(int which) {
  AStar& s = which == 0 ? lrs_ : hrs_;
  Workers& w = *workers_;
  Stopwatch sw;
  Outcome out = Outcome::kNotRun;
  for (;;) {
    if (s.state() != SearchState::kRunning) {
      out = final_outcome(s);
      break;
    }
    if (w.stop[which].load(std::memory_order_acquire)) {
      out = which == 0 ? Outcome::kSuspended : Outcome::kCancelled;
      break;
    }
    if (w.clock.elapsed_s() > opts_.wall_cap_s) {
      out = Outcome::kWallCap;
      break;
    }
    const StepResult r = s.step(opts_.batch_expansions);
    if (r.found()) {
      int expected = 0;
      if (w.winner.compare_exchange_strong(expected, which + 1, std::memory_order_acq_rel)) {
        w.stop[1 - which].store(true, std::memory_order_release);
      }
      out = Outcome::kFound;
      break;
    }
    if (r.failed()) {
      out = Outcome::kFailed;
      break;
    }
  }
  (which == 0 ? lrs_report_ : hrs_report_) = report_of(s, out, sw.elapsed_s());
}

void MrSearch::run_parallel(MrDecision& d) {
  Workers& w = *workers_;
  w.winner.store(0);
  w.stop[0].store(false);
  w.stop[1].store(false);
  w.clock.reset();
  if (opts_.persistent_workers) {
    w.start_threads(this);
    w.run_persistent();
  } else {
    std::thread t0(&MrSearch::worker_body, this, 0);
    std::thread t1(&MrSearch::worker_body, this, 1);
    t0.join();
    t1.join();
  }
  const int win = w.winner.load(std::memory_order_acquire);
  d.winner = win == 1 ? Winner::kLRS : win == 2 ? Winner::kHRS : Winner::kNone;
}

void MrSearch::run_interleaved(MrDecision& d) {
  Stopwatch total;
  AStar* s[2] = {&lrs_, &hrs_};
  const double weight[2] = {1.0, opts_.hrs_expansion_weight};
  double spent[2] = {0, 0};
  Outcome out[2] = {Outcome::kNotRun, Outcome::kNotRun};
  const double batch = static_cast<double>(opts_.batch_expansions);
  double t = 0;
  int winner = -1;
  while (s[0]->state() == SearchState::kRunning || s[1]->state() == SearchState::kRunning) {
    if (total.elapsed_s() > opts_.wall_cap_s) {
      for (int i = 0; i < 2; ++i) {
        if (s[i]->state() == SearchState::kRunning) out[i] = Outcome::kWallCap;
      }
      break;
    }
    t += batch;
    // The LRS first: if it reaches its goal at virtual time t_l, the HRS only runs the expansions
    // that finish strictly before t_l (a tie goes to the LRS), and wins only if it gets there.
    std::int64_t limit[2] = {static_cast<std::int64_t>(std::floor(t / weight[0])),
                             static_cast<std::int64_t>(std::floor(t / weight[1]))};
    bool found[2] = {false, false};
    for (int i = 0; i < 2; ++i) {
      if (s[i]->state() != SearchState::kRunning) continue;
      if (i == 1 && found[0]) {
        const double t_l = static_cast<double>(s[0]->expanded()) * weight[0];
        limit[1] = std::min(limit[1], static_cast<std::int64_t>(std::ceil(t_l / weight[1])) - 1);
      }
      const std::int64_t n = limit[i] - s[i]->expanded();
      if (n <= 0) continue;
      Stopwatch sw;
      found[i] = s[i]->step(n).found();
      spent[i] += sw.elapsed_s();
    }
    if (found[1]) {
      winner = 1;
      break;
    }
    if (found[0]) {
      winner = 0;
      break;
    }
  }
  for (int i = 0; i < 2; ++i) {
    if (out[i] != Outcome::kNotRun) continue;  // wall cap
    if (s[i]->state() == SearchState::kRunning) {
      out[i] = i == 0 ? Outcome::kSuspended : Outcome::kCancelled;
    } else {
      out[i] = final_outcome(*s[i]);
    }
  }
  lrs_report_ = report_of(lrs_, out[0], spent[0]);
  hrs_report_ = report_of(hrs_, out[1], spent[1]);
  d.winner = winner == 0 ? Winner::kLRS : winner == 1 ? Winner::kHRS : Winner::kNone;
}

bool MrSearch::lrs_resumable() const { return searched_ && lrs_.state() == SearchState::kRunning; }

Expected<std::vector<Eigen::Vector3d>> MrSearch::wake_lrs() {
  if (!searched_ || lrm_ == nullptr)
    return Error(ErrorCode::kFailed, "MrSearch::wake_lrs: nothing to wake (no search yet)");
  Stopwatch sw;
  while (lrs_.state() == SearchState::kRunning) {
    if (sw.elapsed_s() > opts_.wall_cap_s) {
      lrs_report_ = report_of(lrs_, Outcome::kWallCap, sw.elapsed_s());
      return Error(ErrorCode::kTimeout, "MrSearch::wake_lrs: the LRS hit the wall-clock cap of ", opts_.wall_cap_s,
                   " s after ", lrs_.expanded(), " expansions (it can be woken again)");
    }
    lrs_.step(opts_.batch_expansions);
  }
  lrs_report_ = report_of(lrs_, final_outcome(lrs_), sw.elapsed_s());
  if (lrs_.state() == SearchState::kFound) return lrs_.path_points();
  return Error(ErrorCode::kFailed, "MrSearch::wake_lrs: the LRS failed: ", lrs_.message());
}

}  // namespace tn::search

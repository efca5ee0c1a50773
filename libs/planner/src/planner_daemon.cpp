#include "tn/planner/planner_daemon.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <utility>

#include "tn/core/log.hpp"
#include "tn/core/vehicle.hpp"  // find_repo_file

namespace tn::planner {

namespace {
std::int64_t steady_ns() { return SteadyClock().now(); }
constexpr std::int64_t kLoopStallNs = 1'000'000'000;  // the planning loop outside a step
}  // namespace

Status PlannerNodeConfig::load(const ConfigNode& root) {
  TN_RETURN_IF_ERROR(fields::load(*this, root));
  if (root.has("mission_bounds")) {
    auto b = root.child("mission_bounds");
    if (!b) return b.status();
    map::Aabb box;
    if (!b->has("min") || !b->has("max"))
      return InvalidArgument(b->where(), ": mission_bounds needs min: [x, y, z] and max: [x, y, z] (m)");
    TN_RETURN_IF_ERROR(b->get("min", box.min, Range::Closed(-1e6, 1e6), "m"));
    TN_RETURN_IF_ERROR(b->get("max", box.max, Range::Closed(-1e6, 1e6), "m"));
    if (!box.valid()) return InvalidArgument(b->where("max"), ": mission_bounds.max must be >= min on every axis");
    mission_bounds = box;
  }
  auto r = root.child("receding");
  if (!r) return r.status();
  TN_RETURN_IF_ERROR(receding.load(*r));
  auto rt = root.child("realtime");
  if (!rt) return rt.status();
  return realtime.load(*rt);
}

std::string resolve_repo_path(const std::string& p) {
  if (p.empty() || p[0] == '/') return p;
  const std::string found = find_repo_file(p);
  return found.empty() ? p : found;
}

Expected<double> debug_plan_delay_s() {
  const char* e = std::getenv("TN_DEBUG_PLAN_DELAY_S");
  if (e == nullptr || *e == '\0') return 0.0;
  char* end = nullptr;
  const double v = std::strtod(e, &end);
  if (end == e || *end != '\0' || !(v >= 0 && v <= 600))
    return InvalidArgument("$TN_DEBUG_PLAN_DELAY_S = '", e, "' is not a delay in [0, 600] s");
  return v;
}

std::uint64_t plan_id_base() {
  static const std::uint64_t base = static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
          .count());
  return base;
}

// --- MapExchange

Expected<std::unique_ptr<MapExchange>> MapExchange::create(const PlannerOptions& planner,
                                                           const RecedingOptions& receding) {
  auto ingest = PlanningMapIngest::create(planner, receding);
  if (!ingest) return ingest.status();
  return std::unique_ptr<MapExchange>(new MapExchange(std::move(*ingest)));
}

map::OccupancySnapshot& MapExchange::next_snapshot() {
  if (!next_ || next_.use_count() > 1) next_ = std::make_shared<map::OccupancySnapshot>();
  return *next_;
}

void MapExchange::offer(const Status& decoded) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (spare_) {
      built_ = std::move(*spare_);
      spare_.reset();
    }
  }
  Status st = decoded;
  if (st.ok()) st = ingest_.ingest(*next_, built_);
  std::lock_guard<std::mutex> lock(mu_);
  if (!st.ok()) {
    ++bad_;
    last_error_ = st.message();
    log::warn("tn-planner: map dropped: ", last_error_);
    return;
  }
  snapshot_ = next_;
  if (map_) {
    ++replaced_;
    spare_ = std::move(map_);
  }
  map_ = std::move(built_);
  built_ = map::DualMap{};
  ++built_count_;
  std::swap(next_, published_);
}

std::optional<map::DualMap> MapExchange::take(std::string& last_error, std::uint64_t& bad) {
  std::lock_guard<std::mutex> lock(mu_);
  std::optional<map::DualMap> out;
  out.swap(map_);
  bad = bad_;
  last_error = last_error_;
  return out;
}

void MapExchange::give_back(std::optional<map::DualMap> storage) {
  if (!storage) return;
  std::lock_guard<std::mutex> lock(mu_);
  spare_ = std::move(storage);
}

std::shared_ptr<const map::OccupancySnapshot> MapExchange::snapshot() const {
  std::lock_guard<std::mutex> lock(mu_);
  return snapshot_;
}

// --- MissionFile

Expected<MissionFile> MissionFile::open(const std::string& path, bool watch, const MissionCheckOptions& check) {
  MissionFile f;
  f.path_ = path;
  f.check_ = check;
  if (path.empty()) return f;
  auto m = load_checked_mission(path, nullptr, check);
  if (!m) return m.status();
  f.initial_ = std::move(*m);
  if (watch) {
    auto w = FileWatch::create(path, 0.1);
    if (!w) return w.status();
    f.watch_.emplace(std::move(*w));
  }
  return f;
}

std::optional<Mission> MissionFile::poll(const map::OccupancySnapshot* map, PlannerNode& node) {
  if (!watch_ || !watch_->poll()) return std::nullopt;
  // The mission file changed: load, check against the newest map, apply, or reject with one line.
  ++changes_;
  auto m = load_checked_mission(path_, map, check_);
  if (!m) {
    ++rejected_;
    node.note_error(m.status().message());
    log::warn("tn-planner: mission file change rejected, the running mission '", node.receding().mission().name,
              "' goes on: ", m.status().message());
    return std::nullopt;
  }
  const Eigen::Vector3d& g = m->waypoints.back();
  log::info("tn-planner: mission file ", path_, " changed: applied mission '", m->name, "' (id ", m->id, ", ",
            m->waypoints.size(), " waypoints, goal (", g.x(), ", ", g.y(), ", ", g.z(), ")) in the running process");
  return std::move(*m);
}

// --- StepWatch

StepWatch::StepWatch(TimeNs deadline_ns, TimeNs heartbeat_period_ns)
    : deadline_ns_(deadline_ns), hb_period_ns_(heartbeat_period_ns), loop_ns_(steady_ns()) {}

void StepWatch::loop_iterated() {
  std::lock_guard<std::mutex> lock(mu_);
  loop_ns_ = steady_ns();
}

std::uint64_t StepWatch::begin_step() {
  std::lock_guard<std::mutex> lock(mu_);
  step_start_ns_ = steady_ns();
  return ++step_;
}

bool StepWatch::end_step(std::uint64_t step) {
  std::lock_guard<std::mutex> lock(mu_);
  step_start_ns_ = 0;
  loop_ns_ = steady_ns();
  return abandoned_ == step;
}

StepWatch::Check StepWatch::check() {
  Check c;
  std::lock_guard<std::mutex> lock(mu_);
  const std::int64_t now = steady_ns();
  if (step_start_ns_ == 0) {
    if (now - loop_ns_ > kLoopStallNs) {
      c.healthy = false;
      c.why = str("the planning loop has not iterated for ", ns_to_s(now - loop_ns_), " s");
    }
    return c;
  }
  const std::int64_t ran = now - step_start_ns_;
  if (ran >= hb_period_ns_ && now - last_main_hb_ >= hb_period_ns_) {
    last_main_hb_ = now;
    c.heartbeat =
        str("planning step ", step_, " running for ", ns_to_s(ran), " s (deadline ", ns_to_s(deadline_ns_), " s)");
  }
  c.healthy = ran <= deadline_ns_;
  if (c.healthy) return c;
  if (abandoned_ != step_) {
    abandoned_ = step_;
    log::error("tn-planner: planning step ", step_, " abandoned: running for ", ns_to_s(ran),
               " s, past its deadline of ", ns_to_s(deadline_ns_),
               " s (planner timeout + plan_deadline_margin); its result will not be published and the "
               "watchdog is no longer fed");
  }
  c.why = str("step ", step_, " past its deadline");
  if (!c.heartbeat.empty()) c.heartbeat += ", abandoned past its deadline";
  return c;
}

bool StepWatch::supervise(const Check& c, const std::function<void()>& feed) {
  if (c.healthy) {
    if (starving_) log::info("tn-planner: the planning thread is healthy again: feeding the watchdog");
    starving_ = false;
    feed();
  } else if (!starving_) {
    starving_ = true;
    log::error("tn-planner: not feeding the watchdog: ", c.why);
  }
  return c.healthy;
}

// --- PlannerDaemon

Expected<std::unique_ptr<PlannerDaemon>> PlannerDaemon::create(
    const VehicleConfig& vehicle, const PlannerOptions& planner, const PlannerNodeConfig& config, const Clock& clock,
    MapExchange& maps, MissionFile& missions, StepWatch& watch, double plan_delay_s, std::function<void(double)> wait) {
  if (config.realtime.enabled && apply_realtime(config.realtime, "tn-planner planning").fifo)
    log::info("tn-planner: realtime: SCHED_FIFO ", config.realtime.priority,
              " for the planning thread (the search threads inherit it)");
  auto node = PlannerNode::create(vehicle, planner, config.receding, clock, plan_id_base());
  if (!node) return node.status();
  // The debug hook: a step that plans takes plan_delay_s longer (its start time is fixed from the
  // step's `now`, as for any slow plan).
  if (plan_delay_s > 0) (*node)->set_before_step([wait, plan_delay_s](TimeNs) { wait(plan_delay_s); });
  std::unique_ptr<PlannerDaemon> d(new PlannerDaemon(std::move(*node), config, maps, missions, watch));
  d->announce(plan_delay_s);
  return d;
}

PlannerDaemon::PlannerDaemon(std::unique_ptr<PlannerNode> node, const PlannerNodeConfig& config, MapExchange& maps,
                             MissionFile& missions, StepWatch& watch)
    : node_(std::move(node)),
      maps_(maps),
      missions_(missions),
      watch_(watch),
      pending_(missions.initial()),
      heartbeat_(s_to_ns(config.heartbeat_period_s)) {}

void PlannerDaemon::announce(double plan_delay_s) const {
  log::info(
      "tn-planner: debug stall hook: SIGUSR2 blocks the main loop, which feeds the watchdog, for "
      "$TN_DEBUG_STALL_S s (default 3)");
  log::info("tn-planner: published plan ids are ", plan_id_base(), " + the attempt number");
  const bool w = missions_.watching();
  log::info("tn-planner: pid ", ::getpid(), w ? ", watching the mission file " : "", w ? missions_.path() : "",
            w ? " for changes" : "");
  if (plan_delay_s > 0)
    log::warn("tn-planner: debug plan delay hook: $TN_DEBUG_PLAN_DELAY_S = ", plan_delay_s,
              " s added to every planning step");
  log::info("tn-planner: a planning step's deadline is ", ns_to_s(watch_.deadline_ns()),
            " s (planner timeout + plan_deadline_margin); the main thread feeds the watchdog");
}

PlannerNodeOutputs PlannerDaemon::step(PlannerNodeInputs in, TimeNs now) {
  std::optional<Mission> pending = std::move(pending_);
  pending_.reset();
  if (!in.mission) in.mission = std::move(pending);  // tn/mission replaces the file's first mission
  if (auto m = missions_.poll(maps_.snapshot().get(), *node_)) in.mission = std::move(*m);
  std::string map_error;
  in.map = maps_.take(map_error, bad_maps_);
  if (!map_error.empty()) node_->note_error(map_error);
  const std::uint64_t step = watch_.begin_step();
  PlannerNodeOutputs out = node_->tick(std::move(in), now);
  if (watch_.end_step(step)) {
    // Past its deadline the main thread gave it up: nothing of it is published as a success.
    log::error("tn-planner: step ", step, " returned after it was abandoned",
               out.plan ? ": its plan is dropped, not published" : "");
    out.plan.reset();
    for (auto& st : out.status) {
      st.state = NodeStatus::State::kFailed;
      st.reason = str("[abandoned] the step ran past its deadline (", ns_to_s(watch_.deadline_ns()), " s)",
                      st.reason.empty() ? "" : "; ", st.reason);
    }
  }
  maps_.give_back(std::move(out.replaced_map));
  out.replaced_map.reset();
  return out;
}

Health PlannerDaemon::health() const {
  return node_->starting() ? Health::kStarting : node_->degraded() ? Health::kDegraded : Health::kRunning;
}

std::string PlannerDaemon::heartbeat_detail(const PlannerDropped& dropped) {
  node_->set_extra_detail(str("bad_maps ", bad_maps_, " mission_file ", missions_.changes() - missions_.rejected(), "/",
                              missions_.changes(), " odom_invalid ", dropped.odometry, " map_invalid ", dropped.map,
                              " mission_invalid ", dropped.mission));
  return node_->heartbeat_detail();
}

}  // namespace tn::planner

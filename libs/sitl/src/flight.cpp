#include "tn/sitl/flight.hpp"

#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <thread>

#include "tn/core/config.hpp"
#include "tn/sitl/busy_load.hpp"
#include "tn/sitl/observer.hpp"
#include "tn/sitl/offline.hpp"
#include "tn/sitl/process.hpp"
#include "tn/sitl/score.hpp"
#include "tn/sitl/summary.hpp"
#include "tn/transport/shm_files.hpp"

namespace tn::sitl {
namespace {

namespace fs = std::filesystem;

void sleep_ms(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

/// The LiDAR mount from the driver config (sim.lidar.extrinsic; the defaults if the file does not load).
Status read_lidar_mount(const std::string& driver_config, ObserverOptions& o) {
  auto dc = ConfigNode::load_file(driver_config);
  if (!dc) return Status::Ok();
  TN_RETURN_IF_ERROR(dc->get("sim.lidar.extrinsic.translation", o.lidar_translation_m, Range::Closed(-10, 10), "m"));
  return dc->get("sim.lidar.extrinsic.rpy", o.lidar_rpy_deg, Range::Closed(-360, 360), "deg");
}

/// A flight's process: stdout and stderr in `log`, no inherited participant id, SIGTERM with 0.5 s
/// grace if still running on destruction.
ProcessOptions supervised(const std::string& name, const std::string& log) {
  ProcessOptions o;
  o.name = name;
  o.stdout_path = log;
  o.destroy_grace_s = 0.5;
  o.participant_id = ProcessOptions::kNoParticipantId;
  return o;
}

/// What the supervision loop reads of the observation each cycle.
struct Glance {
  TimeNs now = 0;
  bool reached = false, running = false;
  std::size_t plans = 0, status = 0;
  Eigen::Vector3d p = Eigen::Vector3d::Constant(kNaN);
  double speed_mps = 0;
  std::string planner_detail, driver_detail, tracker_detail;
  std::map<std::string, std::uint64_t> heartbeats;
};

Glance glance(Observation& obs) {
  Glance g;
  g.now = obs.now;
  g.reached = obs.goal_reached;
  g.running = obs.running;
  g.plans = obs.plans.size();
  g.status = obs.status.size();
  if (!obs.truth.empty()) {
    g.p = obs.truth.back().p;
    g.speed_mps = obs.truth.back().v.norm();
  }
  // operator[] as ever: the summary's heartbeat_detail lists these daemons even if they never sent one.
  g.planner_detail = obs.hb_detail["tn-planner"];
  g.driver_detail = obs.hb_detail["tn-driver"];
  g.heartbeats = obs.hb_count;
  return g;
}

/// The value of `key=` in a heartbeat detail ("" if absent).
std::string detail_field(const std::string& detail, const std::string& key) {
  const auto k = detail.find(key + "=");
  if (k == std::string::npos) return "";
  const std::size_t from = k + key.size() + 1;
  return detail.substr(from, detail.find(' ', k) - from);
}

class Flight {
 public:
  explicit Flight(const FlyOptions& o)
      : o_(o),
        faults_(
            o.faults, [this] { return wall_s(); }, o.quiet) {}
  Expected<FlyResult> run();

 private:
  double wall_s() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_begin_).count();
  }
  bool stop_requested() const { return o_.stop && o_.stop->signal != 0; }
  Status start_recorder();
  bool start(const std::string& name, std::vector<std::string> args);
  bool start_daemons();
  void wait_for_driver();
  void supervise();
  bool daemon_exited();
  void step_faults();
  void print_progress(const Glance& g);
  void stop_all();
  FlyResult evaluate();
  void print_report(const FlightScore& f) const;
  Process* daemon(const std::string& name) {
    for (auto& d : daemons_)
      if (d->name() == name) return d.get();
    return nullptr;
  }

  const FlyOptions& o_;
  std::unique_ptr<BusObserver> observer_;
  std::vector<std::unique_ptr<Process>> daemons_;  // in start order
  std::unique_ptr<Process> recorder_;
  FaultInjector faults_;
  std::chrono::steady_clock::time_point wall_begin_ = std::chrono::steady_clock::now();
  std::string why_stop_;
  TimeNs t_begin_ = -1;  // sim time the flight started (the clock ran)
  double last_print_ = -1e9;
  std::set<std::string> shm_files_;
  std::map<std::string, int> codes_;
  Observation obs_;  // after the flight
};

Expected<FlyResult> Flight::run() {
  // --load: forked before any DDS entity exists here (the children share none of its state).
  BusyLoad load(o_.load);
  ObserverOptions oo;
  oo.domain_id = o_.domain_id;
  oo.world = o_.world;
  TN_RETURN_IF_ERROR(read_lidar_mount(o_.configs.driver, oo));
  auto observer = BusObserver::create(oo);
  if (!observer) return observer.status();
  observer_ = std::move(*observer);
  wall_begin_ = std::chrono::steady_clock::now();
  TN_RETURN_IF_ERROR(start_recorder());
  if (start_daemons()) supervise();
  // Let the vehicle settle a moment after the goal so the end of the flight is recorded.
  if (why_stop_ == "goal reached") sleep_ms(300);
  stop_all();
  load.stop();
  if (recorder_) codes_["tn-record"] = recorder_->stop(30.0);  // finishing the file (summary) takes a moment
  if (!o_.quiet) std::printf("fly: stopped: %s\n", why_stop_.c_str());
  obs_ = observer_->finish();
  return evaluate();
}

Status Flight::start_recorder() {
  // `tn record` joins first, so it has every writer from its first sample on.
  if (o_.record_path.empty()) return Status::Ok();
  const std::string log = (o_.out_dir / "tn-record.log").string();
  recorder_ = std::make_unique<Process>(
      std::vector<std::string>{o_.tn_executable, "record", o_.record_path, "--domain", std::to_string(o_.domain_id)},
      supervised("tn-record", log));
  if (!recorder_->started()) return InvalidArgument("cannot start `", o_.tn_executable, " record`");
  // Ready once it says "recording to" (its participant exists), at most 10 s.
  for (int i = 0; i < 1000 && !stop_requested(); ++i) {
    const std::string text = recorder_->out();
    if (text.find("recording to") != std::string::npos) break;
    if (recorder_->poll()) return InvalidArgument("tn record exited at start: ", text.substr(0, 400));
    sleep_ms(10);
  }
  return Status::Ok();
}

bool Flight::start(const std::string& name, std::vector<std::string> args) {
  const std::string& exe = o_.executables.at(name);
  args.insert(args.begin(), exe);
  daemons_.push_back(
      std::make_unique<Process>(std::move(args), supervised(name, (o_.out_dir / (name + ".log")).string())));
  if (daemons_.back()->started()) return true;
  std::fprintf(stderr, "tn fly: cannot start %s\n", exe.c_str());
  return false;
}

bool Flight::start_daemons() {
  // The driver (paused until the first command), mapper, planner; the tracker last, once the
  // others are up, since its first command starts the sim clock.
  const DaemonConfigs& c = o_.configs;
  std::vector<std::string> dargs = {"--config", c.driver, "--world", o_.world_mesh};
  if (o_.start) dargs.insert(dargs.end(), {"--start", str(o_.start->x(), ",", o_.start->y(), ",", o_.start->z())});
  if (!o_.rate_factor.empty()) dargs.insert(dargs.end(), {"--rate-factor", o_.rate_factor});
  bool ok = start("tn-driver", dargs) && start("tn-mapper", {"--config", c.mapper}) &&
            start("tn-planner", {"--config", c.planner_node, "--planner", c.planner, "--mission", o_.mission_path});
  if (ok) {
    wait_for_driver();
    // Give discovery among the others a moment.
    for (int i = 0; i < 150 && why_stop_.empty() && !stop_requested(); ++i) sleep_ms(10);
    if (why_stop_.empty() && !stop_requested()) ok = start("tn-tracker", {"--config", c.tracker});
  }
  if (!o_.quiet)
    std::printf("fly: domain %d, world %s, mission %s, logs in %s\n", o_.domain_id, o_.world_mesh.c_str(),
                o_.mission_path.c_str(), o_.out_dir.c_str());
  std::fflush(stdout);
  return ok;
}

void Flight::wait_for_driver() {
  // At most 30 s wall for the driver's heartbeat (sent on the wall clock while its sim clock is
  // paused; the mapper's and planner's follow the paused sim clock, so only their first one exists).
  while (wall_s() < 30 && !stop_requested()) {
    if (observer_->locked([](Observation& obs) { return obs.hb_state.count("tn-driver") > 0; })) return;
    for (auto& d : daemons_)
      if (d->poll()) why_stop_ = str(d->name(), " exited with ", *d->poll(), " at start");
    if (!why_stop_.empty()) return;
    sleep_ms(50);
  }
  if (wall_s() >= 30) why_stop_ = "tn-driver did not come up within 30 s";
}

bool Flight::daemon_exited() {
  for (auto& d : daemons_) {
    if (faults_.expected_down(d->name())) continue;
    if (auto c = d->poll()) {
      why_stop_ = str(d->name(), " exited with ", *c);
      return true;
    }
  }
  return false;
}

void Flight::step_faults() {
  FaultView v;
  observer_->locked([&](Observation& obs) {
    if (t_begin_ >= 0) v.t_s = ns_to_s(obs.now - t_begin_);
    if (!obs.truth.empty()) v.speed_mps = obs.truth.back().v.norm();
    v.plans = obs.plans.size();
    v.heartbeats = obs.hb_count;
    v.tracker_mode = detail_field(obs.hb_detail["tn-tracker"], "mode");  // operator[]: as glance()
  });
  const Status st = faults_.step(v, [this](const std::string& name) { return daemon(name); });
  if (!st.ok()) why_stop_ = st.message();
}

void Flight::supervise() {
  while (why_stop_.empty()) {
    if (stop_requested()) {
      why_stop_ = str("signal ", o_.stop->signal.load(), " from pid ", o_.stop->pid.load());
      break;
    }
    if (daemon_exited()) break;
    if (!faults_.empty()) step_faults();
    if (!why_stop_.empty()) break;
    const Glance g = observer_->locked([&](Observation& obs) {
      if (obs.running && t_begin_ < 0) t_begin_ = obs.now;
      return glance(obs);
    });
    if (g.reached) {
      why_stop_ = "goal reached";
      break;
    }
    if (t_begin_ >= 0 && ns_to_s(g.now - t_begin_) > o_.timeout_s) {
      why_stop_ = str("timeout after ", o_.timeout_s, " sim s");
      break;
    }
    print_progress(g);
    sleep_ms(20);
  }
}

void Flight::print_progress(const Glance& g) {
  if (o_.quiet || wall_s() - last_print_ < 2.0) return;
  last_print_ = wall_s();
  const std::string contacts = g.driver_detail.find("contacts=") == std::string::npos
                                   ? ""
                                   : "contacts=" + detail_field(g.driver_detail, "contacts");
  std::printf("fly: wall %5.1f s  sim %5.1f s  p (%6.2f, %5.2f, %4.2f)  plans %zu/%zu  %s  [%s]\n", wall_s(),
              ns_to_s(g.now), g.p.x(), g.p.y(), g.p.z(), g.plans, g.status, contacts.c_str(),
              g.planner_detail.substr(0, g.planner_detail.find(" map_ms")).c_str());
  std::fflush(stdout);
}

void Flight::stop_all() {
  // The shared-memory files each running daemon owns (its DDS segments and their lock files).
  for (auto& d : daemons_)
    if (d->started() && !d->poll())
      for (const auto& f : transport::shm_files_locked_by(d->pid())) shm_files_.insert(f);
  for (auto it = daemons_.rbegin(); it != daemons_.rend(); ++it) codes_[(*it)->name()] = (*it)->stop(5.0);
}

FlyResult Flight::evaluate() {
  std::sort(obs_.plans.begin(), obs_.plans.end(), [](const Plan& a, const Plan& b) { return a.id < b.id; });
  ScoreInputs in;
  in.world = o_.world;
  in.gap_band_m = o_.gap_band_m;
  in.contacts = contacts_from_driver_log(Process::slurp((o_.out_dir / "tn-driver.log").string()));
  const std::vector<TrackedSample> samples =
      track(obs_, o_.world ? o_.world->gaps : std::vector<map::Gap>{}, o_.gap_band_m);
  for (const Status& st :
       {write_truth_csv(o_.out_dir / "truth.csv", samples), write_plans_csv(o_.out_dir / "plans.csv", obs_.plans),
        write_status_csv(o_.out_dir / "status.csv", obs_.status)})
    if (!st.ok()) std::fprintf(stderr, "tn fly: %s\n", st.message().c_str());
  // The flight against an offline plan of the same mission (the file as it is now).
  const auto mission = planner::load_mission(o_.mission_path);
  in.mission = mission ? &*mission : nullptr;
  in.offline = plan_offline({o_.world_mesh, o_.world, o_.start, o_.configs.planner}, mission);
  if (!o_.quiet)
    std::printf("fly: offline plan of the mission on the full world: %s\n",
                in.offline.note == "ok" ? str(in.offline.duration_s, " s, ", in.offline.length_m, " m").c_str()
                                        : in.offline.note.c_str());
  const FlightScore score = score_flight(obs_, samples, in);
  RunFacts run{why_stop_, wall_s(), o_.load, codes_, {}, shm_files_, faults_.shm_files_killed(), faults_.events()};
  for (const auto& d : daemons_) run.pids.emplace_back(d->name(), std::vector<int>(d->pids().begin(), d->pids().end()));
  FlyResult result{summary_json(score, obs_, run), false};
  std::ofstream(o_.out_dir / "summary.json") << result.summary << "\n";
  print_report(score);
  std::printf("FLY %s\n", result.summary.c_str());
  std::fflush(stdout);
  bool daemons_ok = true;
  for (const auto& [n, c] : codes_) daemons_ok &= c == 0;
  result.success = score.reached && score.contacts == 0 && daemons_ok;
  return result;
}

void Flight::print_report(const FlightScore& f) const {
  if (o_.quiet) return;
  const TrackingScore& t = f.tracking;
  const PlanningScore& p = f.planning;
  std::printf("fly: goal %s, contacts %ld, flight %.1f s (sim), %.1f s wall\n", f.reached ? "reached" : "NOT reached",
              f.contacts, f.flight_s, wall_s());
  std::printf("fly: tracking RMS %.3f m overall, %.3f m in the gaps (%zu samples, max %.3f m)\n", t.rms_m, t.gap_rms_m,
              t.gap_samples, t.gap_samples ? t.gap_max_m : 0.0);
  std::printf(
      "fly: %zu plans published, %zu failed attempts, %.2f plans/s; median plan %.1f ms (all attempts %.1f ms)\n",
      f.replans, p.failures, f.flight_s > 0 ? f.replans / f.flight_s : 0.0, p.median_ms, p.attempt_median_ms);
  std::printf("fly: stage medians [ms]: lqmt %.2f  search %.2f  corridor %.2f  se3 %.2f  r3 %.2f  verify %.2f\n",
              p.stages.lqmt, p.stages.search, p.stages.corridor, p.stages.se3, p.stages.r3, p.stages.verify);
  if (first_wall(o_.world))
    std::printf("fly: first plan at sim %.2f s; first scan with returns from wall 1 at sim %.2f s\n", f.first_plan_s,
                f.first_wall_scan_s);
  if (faults_.events().empty()) return;
  std::printf("fly: faults injected:\n  %-6s %-11s %3s %8s %7s %5s %9s %8s %6s  %s\n", "action", "daemon", "#", "t[s]",
              "v[m/s]", "exit", "restart", "back[s]", "plans", "tracker modes");
  for (const FaultEvent& e : faults_.events()) {
    std::string modes;
    for (const auto& m : e.tracker_modes) modes += (modes.empty() ? "" : ",") + m;
    std::printf("  %-6s %-11s %3d %8.2f %7.2f %5d %9.2f %8.2f %6zu  %s\n", to_string(e.action).data(), e.daemon.c_str(),
                e.index, e.t_s, e.speed_mps, e.exit_code, e.restarted_s, e.back_s >= 0 ? e.back_s - e.t_s : kNaN,
                e.plans_while_down, modes.c_str());
  }
}

}  // namespace

Expected<FlyResult> fly(const FlyOptions& options) { return Flight(options).run(); }

}  // namespace tn::sitl

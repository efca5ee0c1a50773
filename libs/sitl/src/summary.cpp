#include "tn/sitl/summary.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>

#include "tn/core/json_write.hpp"

namespace tn::sitl {
namespace {

/// One JSON object's members in order, appended to `out` with tn::json's escaper; values are given
/// as JSON text, or as numbers with a fixed count of decimals.
class Members {
 public:
  explicit Members(std::string& out) : out_(out) { out_ += '{'; }
  ~Members() { out_ += '}'; }
  Members(const Members&) = delete;
  Members& operator=(const Members&) = delete;

  Members& json(std::string_view key, std::string_view text) {
    out_ += first_ ? "" : ", ";
    first_ = false;
    json::append_string(out_, key);
    out_ += ": ";
    out_ += text;
    return *this;
  }
  Members& num(std::string_view key, double x, int prec = 4) { return json(key, fixed(x, prec)); }
  Members& count(std::string_view key, long long n) { return json(key, std::to_string(n)); }
  Members& str(std::string_view key, std::string_view s) { return json(key, json::quote(s)); }

 private:
  std::string& out_;
  bool first_ = true;
};

/// "[a, b, ...]" of each item's JSON text.
template <typename Range, typename F>
std::string array(const Range& items, F to_json) {
  std::string out = "[";
  for (const auto& item : items) out += (out.size() > 1 ? ", " : "") + to_json(item);
  return out + "]";
}
std::string quoted(const std::string& s) { return json::quote(s); }
double or_nan(double x) { return x >= 0 ? x : kNaN; }

std::string fault_json(const FaultEvent& e) {
  std::string out;
  {
    Members m(out);
    m.str("action", to_string(e.action)).str("daemon", e.daemon).count("index", e.index).num("t_s", e.t_s, 3);
    m.num("speed_mps", e.speed_mps, 3).count("exit_code", e.exit_code).num("restarted_s", or_nan(e.restarted_s), 3);
    m.num("back_s", or_nan(e.back_s), 3).count("retries", e.retries).count("plans_while_down", e.plans_while_down);
    m.json("tracker_modes", array(e.tracker_modes, quoted));
  }
  return out;
}

std::string stage_json(const StageMedians& s) {
  std::string out;
  {
    Members m(out);
    m.num("lqmt", s.lqmt, 3).num("search", s.search, 3).num("corridor", s.corridor, 3).num("se3", s.se3, 3);
    m.num("r3", s.r3, 3).num("verify", s.verify, 3).num("refine", s.refine, 3);
  }
  return out;
}

/// The score's members: outcome, planning, fluency, tracking, timing.
void score_members(Members& m, const FlightScore& f, const Observation& obs) {
  const double rate = f.flight_s > 0 ? static_cast<double>(f.replans) / f.flight_s : kNaN;
  m.json("reached", f.reached ? "true" : "false").count("contacts", f.contacts);
  m.num("gap_rms_error_m", f.tracking.gap_rms_m).count("replans", f.replans);
  m.num("replan_median_ms", f.planning.median_ms, 2).num("flight_time_s", f.flight_s, 2);
  m.num("replan_rate_hz", rate, 3).count("plan_failures", f.planning.failures);
  m.num("attempt_median_ms", f.planning.attempt_median_ms, 2);
  m.num("offline_duration_s", f.offline.duration_s, 3).num("offline_length_m", f.offline.length_m, 3);
  m.num("flown_length_m", f.progress.flown_length_m, 3);
  m.num("time_ratio", f.time_ratio, 3).num("length_ratio", f.length_ratio, 3);
  m.count("progress_reversals", f.progress.reversals).count("recoveries", f.planning.recoveries);
  m.num("attempt_success_rate", f.planning.attempt_success_rate, 3).str("offline_plan", f.offline.note);
  m.json("stage_median_ms", stage_json(f.planning.stages));
  m.num("rms_error_m", f.tracking.rms_m).num("gap_max_error_m", f.tracking.gap_max_m);
  m.count("gap_samples", f.tracking.gap_samples).num("goal_distance_m", f.goal_distance_m, 3);
  m.num("first_plan_sim_s", f.first_plan_s, 3).num("first_wall_scan_sim_s", f.first_wall_scan_s, 3);
  m.count("first_wall_points", obs.first_wall_points).num("start_wall_distance_m", f.start_wall_distance_m, 3);
  m.num("sim_time_s", ns_to_s(obs.now), 2);
}

}  // namespace

std::string fixed(double x, int prec) {
  if (!std::isfinite(x)) return "null";
  char b[64];
  std::snprintf(b, sizeof(b), "%.*f", prec, x);
  return b;
}

std::string summary_json(const FlightScore& f, const Observation& obs, const RunFacts& run) {
  std::string out;
  {
    Members m(out);
    score_members(m, f, obs);
    m.num("wall_time_s", run.wall_time_s, 1).str("stop", run.stop).count("load", run.load);
    std::string codes;
    {
      Members c(codes);
      for (const auto& [name, code] : run.exit_codes) c.count(name, code);
    }
    m.json("exit_codes", codes);
    m.json("final_position", array(f.final_position, [](double x) { return fixed(x, 3); }));
    m.count("maps_received", obs.maps_received).num("map_gap_max_s", ns_to_s(obs.map_gap_max_ns), 3);
    m.count("plan_samples", obs.plan_samples).count("plan_samples_unseen", obs.plan_samples_unseen);
    m.count("plans_unseen", obs.plans_unseen).count("plan_samples_occupied", obs.plan_samples_occupied);
    m.count("plan_samples_outside_map", obs.plan_samples_outside);
    std::string pids, restarts, details;
    {
      Members p(pids), r(restarts), d(details);
      for (const auto& [name, list] : run.pids) {
        p.json(name, array(list, [](int pid) { return std::to_string(pid); }));
        r.count(name, list.empty() ? 0 : static_cast<long long>(list.size()) - 1);
      }
      for (const auto& [name, detail] : obs.hb_detail) d.str(name, detail);
    }
    m.json("pids", pids).json("restarts", restarts).json("heartbeat_detail", details);
    m.json("shm_files", array(run.shm_files, quoted)).json("shm_files_killed", array(run.shm_files_killed, quoted));
    m.json("faults", array(run.faults, fault_json));
  }
  return out;
}

Status write_truth_csv(const std::filesystem::path& path, const std::vector<TrackedSample>& samples) {
  std::ofstream out(path);
  out << "t,x,y,z,vx,vy,vz,rx,ry,rz,in_gap\n";
  for (const TrackedSample& t : samples) {
    const TruthSample& s = t.truth;
    const Eigen::Vector3d r = t.reference ? *t.reference : Eigen::Vector3d::Constant(kNaN);
    char line[256];
    std::snprintf(line, sizeof(line), "%.4f,%.4f,%.4f,%.4f,%.3f,%.3f,%.3f,%.4f,%.4f,%.4f,%d\n", ns_to_s(s.t), s.p.x(),
                  s.p.y(), s.p.z(), s.v.x(), s.v.y(), s.v.z(), r.x(), r.y(), r.z(), t.in_gap ? 1 : 0);
    out << line;
  }
  return out ? Status::Ok() : InvalidArgument("cannot write '", path.string(), "'");
}

Status write_plans_csv(const std::filesystem::path& path, const std::vector<Plan>& plans) {
  std::ofstream out(path);
  out << "plan_id,t,x,y,z\n";
  for (const Plan& p : plans)
    for (double s = 0;; s += 0.05) {
      const double ss = std::min(s, p.traj.duration());
      const Eigen::Vector3d q = p.traj.position(ss);
      char line[160];
      std::snprintf(line, sizeof(line), "%llu,%.4f,%.4f,%.4f,%.4f\n", static_cast<unsigned long long>(p.id),
                    ns_to_s(p.start_ns) + ss, q.x(), q.y(), q.z());
      out << line;
      if (ss >= p.traj.duration()) break;
    }
  return out ? Status::Ok() : InvalidArgument("cannot write '", path.string(), "'");
}

Status write_status_csv(const std::filesystem::path& path, const std::vector<StatusRow>& status) {
  std::ofstream out(path);
  out << "plan_id,state,t,lqmt_s,search_s,corridor_s,se3_s,r3_s,verify_s,refine_s,total_s,segments,se3_segments,"
         "recovery,reason\n";
  for (const StatusRow& r : status) {
    std::string reason = r.reason;
    std::replace(reason.begin(), reason.end(), ',', ';');
    std::replace(reason.begin(), reason.end(), '\n', ' ');
    out << r.plan_id << ',' << r.state << ',' << fixed(ns_to_s(r.stamp)) << ',' << fixed(r.lqmt, 6) << ','
        << fixed(r.search, 6) << ',' << fixed(r.corridor, 6) << ',' << fixed(r.se3, 6) << ',' << fixed(r.r3, 6) << ','
        << fixed(r.verify, 6) << ',' << fixed(r.refine, 6) << ',' << fixed(r.total, 6) << ',' << r.segments << ','
        << r.se3_segments << ',' << r.recovery << ',' << reason << '\n';
  }
  return out ? Status::Ok() : InvalidArgument("cannot write '", path.string(), "'");
}

}  // namespace tn::sitl

#include "tn/sitl/score.hpp"

#include <algorithm>
#include <cstdlib>
#include <limits>

#include "tn/trajectory/path_metrics.hpp"
#include "tn/transport/msgs.hpp"

namespace tn::sitl {
namespace {

bool succeeded(const StatusRow& r) { return r.state == tn_msgs::PLANNER_STATE_SUCCEEDED; }
bool attempted(const StatusRow& r) { return succeeded(r) || r.state == tn_msgs::PLANNER_STATE_FAILED; }

/// Median over the succeeded attempts of one stage time [s], in ms.
double stage_median_ms(const std::vector<StatusRow>& status, double StatusRow::*stage) {
  std::vector<double> v;
  for (const StatusRow& r : status)
    if (succeeded(r)) v.push_back(r.*stage * 1e3);
  return median(std::move(v));
}

/// Distance still to go along the mission from p, the current waypoint advanced past those within
/// the waypoint radius.
double distance_to_go(const planner::Mission& m, const Eigen::Vector3d& p, std::size_t& wp) {
  const auto& w = m.waypoints;
  while (wp + 1 < w.size() && (p - w[wp]).norm() < m.waypoint_radius_m) ++wp;
  double d = (p - w[wp]).norm();
  for (std::size_t k = wp; k + 1 < w.size(); ++k) d += (w[k + 1] - w[k]).norm();
  return d;
}

}  // namespace

double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::optional<Eigen::Vector3d> reference_at(const std::vector<Plan>& plans, TimeNs t) {
  const Plan* best = nullptr;
  for (const Plan& p : plans)
    if (std::max(p.recv_ns, p.start_ns) <= t && (!best || p.id > best->id)) best = &p;
  if (!best) return std::nullopt;
  const double s = std::clamp(ns_to_s(t - best->start_ns), 0.0, best->traj.duration());
  return best->traj.position(s);
}

std::vector<TrackedSample> track(const Observation& obs, const std::vector<map::Gap>& gaps, double band_m) {
  std::vector<TrackedSample> out;
  out.reserve(obs.truth.size());
  for (const TruthSample& s : obs.truth) {
    bool in_gap = false;
    for (const auto& g : gaps) in_gap |= std::abs((s.p - g.center).dot(g.normal)) <= band_m;
    out.push_back({s, reference_at(obs.plans, s.t), in_gap});
  }
  return out;
}

TrackingScore score_tracking(const std::vector<TrackedSample>& samples) {
  double se_all = 0, se_gap = 0, max_gap = 0;
  std::size_t n_all = 0;
  TrackingScore t;
  for (const TrackedSample& s : samples) {
    if (!s.reference) continue;
    const double e2 = (s.truth.p - *s.reference).squaredNorm();
    se_all += e2;
    ++n_all;
    if (!s.in_gap) continue;
    se_gap += e2;
    ++t.gap_samples;
    max_gap = std::max(max_gap, std::sqrt(e2));
  }
  if (n_all) t.rms_m = std::sqrt(se_all / n_all);
  if (t.gap_samples) {
    t.gap_rms_m = std::sqrt(se_gap / t.gap_samples);
    t.gap_max_m = max_gap;
  }
  return t;
}

std::vector<std::pair<TimeNs, TimeNs>> recovery_intervals(const std::vector<StatusRow>& status) {
  std::vector<std::pair<TimeNs, TimeNs>> iv;
  bool in_recovery = false;
  for (const StatusRow& r : status) {
    if (!attempted(r)) continue;
    if (!r.recovery.empty() && !in_recovery) {
      iv.emplace_back(r.stamp, std::numeric_limits<TimeNs>::max());
      in_recovery = true;
    } else if (r.recovery.empty() && in_recovery && succeeded(r)) {
      iv.back().second = r.stamp;
      in_recovery = false;
    }
  }
  return iv;
}

PlanningScore score_planning(const std::vector<StatusRow>& status) {
  PlanningScore p;
  std::vector<double> ok_total, all_total;
  for (const StatusRow& r : status) {
    if (!attempted(r)) continue;
    all_total.push_back(r.total * 1e3);
    if (succeeded(r))
      ok_total.push_back(r.total * 1e3);
    else
      ++p.failures;
  }
  p.median_ms = median(ok_total);
  p.attempt_median_ms = median(all_total);
  if (!all_total.empty())
    p.attempt_success_rate = static_cast<double>(ok_total.size()) / static_cast<double>(all_total.size());
  p.recoveries = static_cast<int>(recovery_intervals(status).size());
  p.stages = {stage_median_ms(status, &StatusRow::lqmt),     stage_median_ms(status, &StatusRow::search),
              stage_median_ms(status, &StatusRow::corridor), stage_median_ms(status, &StatusRow::se3),
              stage_median_ms(status, &StatusRow::r3),       stage_median_ms(status, &StatusRow::verify),
              stage_median_ms(status, &StatusRow::refine)};
  return p;
}

ProgressScore score_progress(const std::vector<TruthSample>& truth, const planner::Mission* mission,
                             const std::vector<StatusRow>& status, TimeNs t0, TimeNs t_end) {
  ProgressScore out;
  const auto recoveries = recovery_intervals(status);
  std::vector<double> to_go;
  std::vector<char> excluded;
  std::size_t wp = 0;
  const TruthSample* prev = nullptr;
  for (const TruthSample& s : truth) {
    if (s.t < t0 || s.t > t_end) continue;
    if (prev) out.flown_length_m += (s.p - prev->p).norm();
    prev = &s;
    if (!mission || mission->waypoints.empty()) continue;
    to_go.push_back(distance_to_go(*mission, s.p, wp));
    bool recovering = false;
    for (const auto& [a, b] : recoveries) recovering |= s.t >= a && s.t < b;
    excluded.push_back(recovering ? 1 : 0);
  }
  out.reversals = traj::count_progress_reversals(to_go, kReversalThreshold_m, excluded);
  return out;
}

FlightScore score_flight(const Observation& obs, const std::vector<TrackedSample>& samples, const ScoreInputs& in) {
  FlightScore f;
  f.reached = obs.goal_reached;
  f.contacts = in.contacts;
  const Plan* first = nullptr;
  for (const Plan& p : obs.plans)
    if (!first || p.id < first->id) first = &p;
  f.t0 = first ? first->start_ns : 0;
  f.t_end = obs.goal_reached ? obs.goal_ns : obs.now;
  f.flight_s = first ? ns_to_s(f.t_end - f.t0) : 0.0;
  f.replans = obs.plans.size();
  f.tracking = score_tracking(samples);
  f.planning = score_planning(obs.status);
  f.progress = score_progress(obs.truth, in.mission, obs.status, f.t0, f.t_end);
  f.offline = in.offline;
  if (f.reached) {
    f.time_ratio = f.flight_s / f.offline.duration_s;
    f.length_ratio = f.progress.flown_length_m / f.offline.length_m;
  }
  if (!obs.truth.empty()) {
    f.final_position = obs.truth.back().p;
    if (in.world) f.goal_distance_m = (obs.truth.back().p - in.world->goal).norm();
    if (const auto wall = first_wall(in.world))
      f.start_wall_distance_m = std::abs((obs.truth.front().p - wall->center).dot(wall->normal));
  }
  if (first) f.first_plan_s = ns_to_s(first->recv_ns);
  if (obs.first_wall_scan_ns) f.first_wall_scan_s = ns_to_s(*obs.first_wall_scan_ns);
  return f;
}

long contacts_from_driver_log(std::string_view text) {
  long contacts = -1;
  for (std::size_t k = text.find("DRIVER {"); k != std::string_view::npos; k = text.find("DRIVER {", k + 1)) {
    const std::size_t eol = std::min(text.find('\n', k), text.size());
    const std::string line(text.substr(k, eol - k));
    const auto c = line.find("\"contacts\": ");
    if (c != std::string::npos) contacts = std::atol(line.c_str() + c + 12);
  }
  return contacts;
}

}  // namespace tn::sitl

#include "tn/sitl/observation.hpp"

#include <algorithm>
#include <cmath>

namespace tn::sitl {
namespace {

Eigen::Vector3i cell_of(const Eigen::Vector3d& p, const Eigen::Vector3d& origin, double res) {
  const Eigen::Vector3d rel = (p - origin) / res;
  return {static_cast<int>(std::floor(rel.x())), static_cast<int>(std::floor(rel.y())),
          static_cast<int>(std::floor(rel.z()))};
}

bool in_dims(const Eigen::Vector3i& c, const Eigen::Vector3i& dims) {
  return (c.array() >= 0).all() && (c.array() < dims.array()).all();
}

}  // namespace

std::optional<map::Gap> first_wall(const std::optional<map::WorldInfo>& world) {
  if (!world || world->gaps.empty()) return std::nullopt;
  const map::Gap* best = &world->gaps.front();
  for (const auto& g : world->gaps)
    if ((g.center - world->start).norm() < (best->center - world->start).norm()) best = &g;
  return *best;
}

void SeenGrid::init(const map::Aabb& bounds, double resolution_m) {
  res_ = resolution_m;
  origin_ = (bounds.min / res_).array().floor() * res_;
  dims_ = ((bounds.max - origin_) / res_).array().ceil().cast<int>().max(1);
  cells_.assign(static_cast<std::size_t>(dims_.prod()), 0);
}

void SeenGrid::mark(const map::OccupancySnapshot& snap) {
  // Only the overlap of the map's window with the grid (the forest's grid is 2025 x 125 x 50).
  const Eigen::Vector3i off = ((origin_ - snap.origin) / res_).array().round().cast<int>();  // cell 0 in the map
  const Eigen::Vector3i lo = (-off).cwiseMax(0), hi = (snap.dims - off).cwiseMin(dims_);
  for (int z = lo.z(); z < hi.z(); ++z)
    for (int y = lo.y(); y < hi.y(); ++y)
      for (int x = lo.x(); x < hi.x(); ++x)
        if (snap.state(off + Eigen::Vector3i(x, y, z)) != map::CellState::kUnknown)
          cells_[index(Eigen::Vector3i(x, y, z))] = 1;
}

bool SeenGrid::contains(const Eigen::Vector3d& p, bool& seen) const {
  const Eigen::Vector3i c = cell_of(p, origin_, res_);
  const bool in = !cells_.empty() && in_dims(c, dims_);
  seen = in && cells_[index(c)] != 0;
  return in;
}

void Observation::on_clock(TimeNs stamp_ns, double rate_factor) {
  now = std::max(now, stamp_ns);
  if (rate_factor > 0) running = true;
}

bool Observation::on_truth(const TruthSample& s) {
  if (!running) return false;
  truth.push_back(s);
  return true;
}

bool Observation::count_plan_sample(const Eigen::Vector3d& q) {
  ++plan_samples;
  bool inside_any = false, known_any = false;
  for (const auto& mp : maps) {
    const Eigen::Vector3i c = cell_of(q, mp->origin, mp->resolution_m);
    if (!in_dims(c, mp->dims)) continue;
    inside_any = true;
    const auto st = mp->state(c);
    known_any |= st != map::CellState::kUnknown;
    if (mp == maps.back() && st == map::CellState::kOccupied) ++plan_samples_occupied;
  }
  // Seen by any map so far (the grid, updated every 5th map) or by one of the last 5 maps.
  bool seen_before = false;
  inside_any |= seen.contains(q, seen_before);
  known_any |= seen_before;
  if (!inside_any) {
    ++plan_samples_outside;
  } else if (!known_any) {
    ++plan_samples_unseen;
    return true;
  }
  return false;
}

void Observation::on_plan(std::uint64_t id, TimeNs start_ns, traj::Trajectory traj) {
  // Against the newest maps: samples in space none of the maps knows, or in occupied cells.
  if (!maps.empty()) {
    bool unseen_plan = false;
    for (double s = 0;; s += 0.05) {
      const double ss = std::min(s, traj.duration());
      unseen_plan |= count_plan_sample(traj.position(ss));
      if (ss >= traj.duration()) break;
    }
    plans_unseen += unseen_plan;
  }
  plans.push_back({id, now, start_ns, std::move(traj)});
}

void Observation::on_map(std::shared_ptr<const map::OccupancySnapshot> snap, const map::Aabb& bounds) {
  if (bounds.valid() && snap->resolution_m > 0) {
    if (seen.empty()) seen.init(bounds, snap->resolution_m);
    if (snap->resolution_m == seen.resolution() && maps_received % 5 == 0) seen.mark(*snap);
  }
  maps.push_back(std::move(snap));
  while (maps.size() > 5) maps.pop_front();
  if (maps_received > 0 && running) map_gap_max_ns = std::max(map_gap_max_ns, now - last_map_ns);
  last_map_ns = now;
  ++maps_received;
}

void Observation::on_status(StatusRow row, bool goal_reached_now) {
  if (goal_reached_now && !goal_reached) {
    goal_reached = true;
    goal_ns = std::max(now, row.stamp);
  }
  status.push_back(std::move(row));
}

void Observation::on_heartbeat(const std::string& node, int state, bool stopping, const std::string& detail) {
  // The last detail before the daemon's "stopping" heartbeat (its counters, in the summary).
  if (!stopping) hb_detail[node] = detail;
  hb_state[node] = state;
  ++hb_count[node];
}

}  // namespace tn::sitl

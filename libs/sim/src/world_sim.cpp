#include "tn/sim/world_sim.hpp"

#include <cmath>

namespace tn::sim {

Status SimulatorOptions::load(const ConfigNode& node) {
  auto q = node.child("quadrotor");
  if (!q) return q.status();
  TN_RETURN_IF_ERROR(quadrotor.load(*q));
  auto l = node.child("lidar");
  if (!l) return l.status();
  TN_RETURN_IF_ERROR(l->get("enabled", lidar_enabled));
  TN_RETURN_IF_ERROR(l->get("motion_distortion", lidar_motion_distortion));
  TN_RETURN_IF_ERROR(lidar.load(*l));
  auto i = node.child("imu");
  if (!i) return i.status();
  TN_RETURN_IF_ERROR(i->get("enabled", imu_enabled));
  TN_RETURN_IF_ERROR(imu.load(*i));
  auto o = node.child("odometry");
  if (!o) return o.status();
  TN_RETURN_IF_ERROR(o->get("enabled", odometry_enabled));
  TN_RETURN_IF_ERROR(odometry.load(*o));
  TN_RETURN_IF_ERROR(node.get("contact_check", contact_check));
  TN_RETURN_IF_ERROR(node.get("ground.enabled", ground_enabled));
  TN_RETURN_IF_ERROR(node.get("ground.z", ground_z_m, Range::Closed(-1e6, 1e6), "m"));
  TN_RETURN_IF_ERROR(node.get("ground.rest_height", ground_rest_height_m, Range::Closed(0, 2), "m"));
  int s = static_cast<int>(seed);
  TN_RETURN_IF_ERROR(node.get("seed", s, Range::Closed(-1, 2147483647)));
  seed = s;
  return validate().with_context(node.where());
}

Status SimulatorOptions::validate() const {
  TN_RETURN_IF_ERROR(quadrotor.validate());
  TN_RETURN_IF_ERROR(lidar.validate());
  TN_RETURN_IF_ERROR(imu.validate());
  TN_RETURN_IF_ERROR(odometry.validate());
  if (!std::isfinite(ground_z_m)) return InvalidArgument("sim.ground.z must be finite");
  if (!(ground_rest_height_m >= 0 && ground_rest_height_m <= 2))
    return InvalidArgument("sim.ground.rest_height = ", ground_rest_height_m, " is outside [0, 2] m");
  return Status::Ok();
}

namespace {
SimulatorOptions seeded(SimulatorOptions o) {
  if (o.seed >= 0) {
    o.lidar.seed = static_cast<std::uint64_t>(o.seed);
    o.imu.seed = static_cast<std::uint64_t>(o.seed) + 1;
    o.odometry.seed = static_cast<std::uint64_t>(o.seed) + 2;
  }
  return o;
}
}  // namespace

Simulator::Simulator(const VehicleConfig& vehicle, const SimulatorOptions& options, MeshBvh bvh)
    : vehicle_(vehicle),
      opt_(seeded(options)),
      bvh_(std::move(bvh)),
      quad_(vehicle, opt_.quadrotor),
      lidar_(opt_.lidar),
      imu_(opt_.imu),
      odom_(opt_.odometry) {}

Expected<Simulator> Simulator::create(const VehicleConfig& vehicle, const SimulatorOptions& options,
                                      const map::TriangleMesh& world, const QuadState& initial, TimeNs start_ns) {
  TN_RETURN_IF_ERROR(vehicle.validate());
  TN_RETURN_IF_ERROR(options.validate());
  auto bvh = MeshBvh::build(world, options.bvh);
  if (!bvh) return bvh.status();
  Simulator sim(vehicle, options, std::move(*bvh));
  TN_RETURN_IF_ERROR(sim.quad_.set_state(initial));
  sim.now_ = start_ns;
  sim.h_ = sim.opt_.quadrotor.step_ns();
  sim.next_imu_ = start_ns + sim.opt_.imu.period_ns();
  sim.next_odom_ = start_ns + sim.opt_.odometry.period_ns();
  sim.next_lidar_ = start_ns + sim.opt_.lidar.period_ns();
  sim.apply_ground();
  sim.pose_history_.emplace_back(start_ns, sim.quad_.state().pose());
  return sim;
}

Status Simulator::set_command(const QuadCommand& command) { return quad_.set_command(command); }

Status Simulator::reset(const QuadState& state) {
  TN_RETURN_IF_ERROR(quad_.set_state(state));
  if (in_contact_ && !contacts_.empty()) contacts_.back().end_ns = now_;
  in_contact_ = false;
  on_ground_ = false;
  apply_ground();
  pose_history_.clear();
  pose_history_.emplace_back(now_, quad_.state().pose());
  return Status::Ok();
}

void Simulator::apply_ground() {
  on_ground_ = false;
  if (!opt_.ground_enabled) return;
  const double z_rest = opt_.ground_z_m + opt_.ground_rest_height_m;
  QuadState s = quad_.state();
  if (s.p.z() > z_rest) return;
  s.p.z() = z_rest;
  s.v.setZero();
  s.w.setZero();
  // Level the attitude, keeping the heading of the body x axis.
  const Eigen::Vector3d x = s.q * Eigen::Vector3d::UnitX();
  const double yaw = std::atan2(x.y(), x.x());
  s.q = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  (void)quad_.set_state(s);
  on_ground_ = true;
}

void Simulator::check_contact(SimEvents& out) {
  if (!opt_.contact_check) return;
  const QuadState& s = quad_.state();
  const Eigen::Vector3d axes(vehicle_.radius_m, vehicle_.radius_m, vehicle_.half_height_m);
  last_query_ = bvh_.ellipsoid_contact(s.p, s.q.toRotationMatrix(), axes);
  if (last_query_.contact) {
    if (!in_contact_) {
      ContactEvent e;
      e.begin_ns = now_;
      e.position = s.p;
      e.point = last_query_.closest_point;
      e.velocity = s.v;
      e.triangle = static_cast<std::uint32_t>(last_query_.triangle);
      e.min_scale = last_query_.scale;
      e.max_penetration_m = std::max(0.0, -last_query_.radial_gap_m);
      e.steps = 1;
      contacts_.push_back(e);
      out.contacts_begun.push_back(e);
      in_contact_ = true;
    } else {
      ContactEvent& e = contacts_.back();
      e.steps++;
      e.min_scale = std::min(e.min_scale, last_query_.scale);
      e.max_penetration_m = std::max(e.max_penetration_m, -last_query_.radial_gap_m);
    }
  } else if (in_contact_) {
    contacts_.back().end_ns = now_;
    in_contact_ = false;
  }
}

Pose Simulator::pose_at(TimeNs t) const {
  if (pose_history_.empty()) return quad_.state().pose();
  if (t <= pose_history_.front().first) return pose_history_.front().second;
  if (t >= pose_history_.back().first) return pose_history_.back().second;
  // Entries are one physics step apart: index directly, then interpolate.
  const TimeNs t0 = pose_history_.front().first;
  std::size_t i = static_cast<std::size_t>((t - t0) / h_);
  i = std::min(i, pose_history_.size() - 2);
  while (i > 0 && pose_history_[i].first > t) --i;
  while (i + 2 < pose_history_.size() && pose_history_[i + 1].first <= t) ++i;
  const auto& [ta, pa] = pose_history_[i];
  const auto& [tb, pb] = pose_history_[i + 1];
  const double a = tb > ta ? static_cast<double>(t - ta) / static_cast<double>(tb - ta) : 0.0;
  return Pose{(1 - a) * pa.p + a * pb.p, pa.q.slerp(a, pb.q)};
}

void Simulator::emit_sensors(SimEvents& out) {
  const QuadState& s = quad_.state();
  if (opt_.imu_enabled && now_ >= next_imu_) {
    const Eigen::Vector3d a = on_ground_ ? Eigen::Vector3d::Zero() : quad_.acceleration();
    out.imu.push_back(imu_.sample(s, a, now_));
  }
  while (next_imu_ <= now_) next_imu_ += opt_.imu.period_ns();
  if (opt_.odometry_enabled && now_ >= next_odom_) out.odometry.push_back(odom_.sample(s, now_));
  while (next_odom_ <= now_) next_odom_ += opt_.odometry.period_ns();
  if (opt_.lidar_enabled && now_ >= next_lidar_) {
    out.lidar.emplace_back();
    if (opt_.lidar_motion_distortion) {
      const TimeNs t0 = now_ - opt_.lidar.period_ns();
      out.lidar.back() = lidar_.scan(
          bvh_, [this](TimeNs t) { return pose_at(t); }, t0);
    } else {
      lidar_.scan_into(bvh_, s.pose(), now_, out.lidar.back());
    }
  }
  while (next_lidar_ <= now_) next_lidar_ += opt_.lidar.period_ns();
}

void Simulator::step(SimEvents& out) {
  quad_.step(h_);
  now_ += h_;
  apply_ground();
  check_contact(out);
  if (opt_.lidar_enabled && opt_.lidar_motion_distortion) {
    pose_history_.emplace_back(now_, quad_.state().pose());
    const TimeNs keep = opt_.lidar.period_ns() + 2 * h_;
    while (pose_history_.size() > 2 && pose_history_.front().first < now_ - keep) pose_history_.pop_front();
  }
  emit_sensors(out);
}

Status Simulator::advance_to(TimeNs t, SimEvents& out) {
  if (t < now_) return InvalidArgument("Simulator::advance_to: t = ", t, " ns is before now = ", now_, " ns");
  while (now_ + h_ <= t) step(out);
  return Status::Ok();
}

}  // namespace tn::sim

#pragma once
// The independent trajectory verifier: checks a finished trajectory against the raw obstacle points,
// the body shape and the vehicle limits, without using anything from the optimiser (corridors,
// penalties, gradients). The planner calls it last; `tn plan`/benches call it on files.
//
// What is checked, per piece, in time order:
//   * well-formedness: finite coefficients, 0 < duration, continuity of p, v, a, j across joints;
//   * collision against the point cloud, over the whole continuum of the piece:
//       R3 piece  : the sphere of radius r + margin around p(t) contains no obstacle point;
//       SE3 piece : the ellipsoid R(t)·diag(r+m, r+m, h+m) around p(t) contains none, R(t) from the
//                   flatness map (tn::traj::flat_to_attitude) with yaw along the velocity tangent.
//                   The body ellipsoid is symmetric about its thrust axis z_b, so only
//                   z_b = normalize(a + g e3) matters for the test; yaw affects body rates only.
//     Sampling: a uniform grid per piece with at most max_step_m of travel per step (Δt = max_step /
//     V, V ≥ max|v| a rigorous Bernstein-hull bound of the piece's speed), never fewer than
//     min_samples_per_piece instants, ends included. Clearance skipping: at an instant whose nearest
//     obstacle point lies at distance D > R (R = r + m, the bounding sphere), every instant until
//     (D − R)/V later is provably free and is not queried. Where the clearance is smaller, every grid
//     instant is tested, so between two tested instants the body moves ≤ max_step_m; the residual
//     sagitta of an unsampled graze is ≤ max_step²/(8R) (≈ 0.04 mm by default), covered by the margin.
//   * limits (when check_limits): |v| ≤ v_max, |a| ≤ a_max, |j| ≤ j_max, thrust |a + g e3| within
//     [thrust_min, thrust_max] and its axis within tilt_max of the vertical at every grid instant
//     (thrust also at the extrema between them: a sign change
//     of d/dt|f|² between two grid instants is refined by bisection on the exact polynomial (two
//     extrema closer than one grid step can hide each other; the error is second order in the step)).
//     Every roll/pitch body-rate component (and the yaw rate with check_yaw_rate) ≤ body_rate_max on
//     the grid. Each limit has a relative tolerance.
//   * bounds (when a grid is given): the centre p(t) stays inside the grid's box.
//
// Cost: about one point-index query per few centimetres of trajectory near obstacles, fewer in the
// open; no heap allocation after the first call on a thread (buffers are reused).

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>

#include "tn/core/config.hpp"
#include "tn/core/fields.hpp"
#include "tn/core/status.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/point_index.hpp"
#include "tn/map/voxel_grid.hpp"
#include "tn/trajectory/trajectory.hpp"

namespace tn::verify {

struct VerifierOptions {
  /// Grows the body before the point test [m], [0, 1]. Must cover the obstacle cloud's sampling
  /// covering radius: clouds from `tn world` are sampled at 5 cm with covering radius 0.75·5 cm =
  /// 3.75 cm, so a body grown by ≥ that margin that contains no sample point cannot touch the true
  /// surface.
  double safety_margin_m = 0.04;
  /// Longest travel between two collision samples [m], (0, 1]: Δt ≤ max_step / max|v|.
  double max_step_m = 0.01;
  /// Absolute-plus-relative tolerance on p, v, a, j jumps at piece joints [-], [0, 1]:
  /// |Δx| ≤ tol·(1 + |x|).
  double continuity_tol = 1e-6;
  /// Check the kinematic/actuator limits (off: geometry and continuity only).
  bool check_limits = true;
  /// Relative slack on every limit [-], [0, 1]: v ≤ v_max·(1 + tol), thrust ≥ thrust_min·(1 − tol).
  double limit_rel_tol = 0.01;
  /// Fewest samples per piece [-], [2, 100000].
  int min_samples_per_piece = 20;
  /// Skip collision queries where the clearance proves the body free (see the header comment).
  bool clearance_skipping = true;
  /// How far beyond the bounding sphere the nearest-point query looks for clearance [m], (0, 5].
  /// Larger skips further in the open but scans more points near walls.
  double clearance_lookahead_m = 0.3;
  /// Stop at the first violation found (faster for rejections; `worst` is then the first).
  bool stop_at_first_violation = false;
  /// Refuse (kMalformed) trajectories needing more samples than this [-], [1000, 1e9].
  int max_samples = 20'000'000;
  /// Heading held where the horizontal speed is below this, for the body-rate yaw term [m/s], (0, 10].
  double yaw_v_min_mps = 0.1;
  /// Include the yaw rate of the velocity-tangent heading in the body-rate limit. Off by default:
  /// the tangent heading turns arbitrarily fast where the horizontal speed passes near zero, the
  /// tracker rate-limits its heading reference, and the body ellipsoid R·diag(r, r, h) is symmetric
  /// about its thrust axis, so heading never affects collision. The roll and pitch rates, which the
  /// position trajectory fixes, are always checked.
  bool check_yaw_rate = false;

  /// The one list of keys, bounds and units (tn/core/fields.hpp): load, validate and docs.
  template <typename Fields>
  void fields(Fields& f) {
    f("safety_margin", safety_margin_m, Range::Closed(0, 1), "m", "grows the body before the point test");
    f("max_step", max_step_m, Range::OpenClosed(0, 1), "m", "longest travel between two collision samples");
    f("continuity_tol", continuity_tol, Range::Closed(0, 1), "", "tolerance on p, v, a, j jumps at piece joints");
    f("check_limits", check_limits, "check the kinematic and actuator limits");
    f("limit_rel_tol", limit_rel_tol, Range::Closed(0, 1), "", "relative slack on every limit");
    f("min_samples_per_piece", min_samples_per_piece, Range::Closed(2, 100000), "", "fewest samples per piece");
    f("clearance_skipping", clearance_skipping, "skip collision queries where the clearance proves the body free");
    f("clearance_lookahead", clearance_lookahead_m, Range::OpenClosed(0, 5), "m",
      "how far beyond the bounding sphere the clearance query looks");
    f("stop_at_first_violation", stop_at_first_violation, "stop at the first violation found");
    f("max_samples", max_samples, Range::Closed(1000, 1e9), "", "refuse trajectories needing more samples");
    f("yaw_v_min", yaw_v_min_mps, Range::OpenClosed(0, 10), "m/s", "heading held below this horizontal speed");
    f("check_yaw_rate", check_yaw_rate, "include the tangent heading's yaw rate in the body-rate limit");
  }
  /// Reads the keys of `fields` present in `node` (all optional). Does not call finish().
  Status load(const ConfigNode& node);
  /// Checks every bound of `fields`.
  Status validate() const;
};

struct Violation {
  enum Kind { kCollision, kSpeed, kAccel, kJerk, kThrust, kBodyRate, kContinuity, kOutOfBounds, kMalformed };
  static constexpr int kNumKinds = 9;
  Kind kind = kMalformed;
  double t = 0.0;                                   ///< Global time [s].
  Eigen::Vector3d where = Eigen::Vector3d::Zero();  ///< Body centre p(t) [m], world.
  /// How much: penetration depth [m] for a collision (along the ray from the centre to the point),
  /// excess over the (tolerance-free) limit in the limit's unit, jump size for continuity, distance
  /// outside the box [m] for bounds, 0 for malformed input.
  double amount = 0.0;
  int piece = -1;  ///< Piece index.
  std::string message;
};
const char* to_string(Violation::Kind kind);

struct VerifyReport {
  bool ok = false;
  /// The worst violation: the most serious kind (malformed > continuity > collision > out of bounds >
  /// thrust > body rate > speed > acceleration > jerk), and within it the largest amount.
  std::optional<Violation> worst;
  int samples = 0;                                 ///< Instants evaluated.
  int collision_queries = 0;                       ///< Point-index queries made (the rest were skipped by clearance).
  std::array<int, Violation::kNumKinds> counts{};  ///< Violating instants per kind.
  double duration_s = 0.0;                         ///< Trajectory duration [s].
  /// Maxima over the grid and the refined extrema (those of the checked pieces when stopped early).
  double max_speed = 0.0, max_accel = 0.0, max_jerk = 0.0, min_thrust = 0.0, max_thrust = 0.0;
  double max_body_rate = 0.0;  ///< Largest |ω_i| over the samples [rad/s].
  double max_tilt_deg = 0.0;   ///< Largest angle of the thrust axis from the vertical [deg].
  /// Smallest D − (r + margin) over the collision queries, D the distance from the centre to the
  /// nearest point [m]; +inf if no point was within reach. Negative means a collision in an R3
  /// piece, but not necessarily in an SE3 piece (its ellipsoid is thinner than the sphere).
  double min_clearance = 0.0;
  /// One line: "ok: 2312 samples, ..." or "collision at t = 1.234 s, p = (..): penetration 0.012 m ...".
  std::string summary() const;
};

/// Verifies `traj`. `bounds_grid` (optional): the body centre must stay inside its box.
VerifyReport verify(const traj::Trajectory& traj, const map::PointIndex& obstacles, const VehicleConfig& vehicle,
                    const VerifierOptions& opts = {}, const map::VoxelGrid* bounds_grid = nullptr);

}  // namespace tn::verify

#pragma once
// A rigid pose and a small deterministic random-number generator shared by the sensor models.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>

namespace tn::sim {

/// Body (or sensor) pose in the world: x_world = q·x_body + p. Quaternion (w, x, y, z), Hamilton.
struct Pose {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();            ///< [m] origin in the world, ENU.
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  ///< body → world rotation.

  Eigen::Vector3d transform(const Eigen::Vector3d& x) const { return q * x + p; }
  /// this ∘ other: `other` expressed in this frame, mapped to this frame's parent.
  Pose operator*(const Pose& other) const { return Pose{q * other.p + p, q * other.q}; }
  Pose inverse() const {
    const Eigen::Quaterniond qi = q.conjugate();
    return Pose{-(qi * p), qi};
  }
};

/// Rotation from roll, pitch, yaw [rad] (R = Rz(yaw)·Ry(pitch)·Rx(roll)).
inline Eigen::Quaterniond quat_from_rpy(double roll, double pitch, double yaw) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
}

/// xoshiro256** (Blackman & Vigna) seeded by splitmix64, with Box–Muller normals. Its output is
/// fixed by the algorithm (unlike std::normal_distribution), so a seed gives the same noise on
/// every platform and standard library.
class Rng {
 public:
  explicit Rng(std::uint64_t seed = 1) { reseed(seed); }
  void reseed(std::uint64_t seed) {
    std::uint64_t x = seed;
    for (auto& si : s_) {
      x += 0x9e3779b97f4a7c15ULL;
      std::uint64_t z = x;
      z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
      z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
      si = z ^ (z >> 31);
    }
    has_spare_ = false;
  }
  std::uint64_t next_u64() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  /// Standard normal.
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double a = 2.0 * M_PI * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }
  Eigen::Vector3d normal3() {
    const double a = normal(), b = normal(), c = normal();
    return {a, b, c};
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace tn::sim

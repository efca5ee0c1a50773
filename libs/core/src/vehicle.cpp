#include "tn/core/vehicle.hpp"

#include <unistd.h>

#include <climits>
#include <cstdlib>
#include <filesystem>

#include "tn/core/config.hpp"

namespace tn {

Status VehicleConfig::validate(const std::string& where) const {
  if (half_height_m > radius_m)
    return InvalidArgument(where, ": body.half_height = ", half_height_m, " must not exceed body.radius = ", radius_m,
                           " m");
  if (thrust_min_mps2 >= thrust_max_mps2)
    return InvalidArgument(where, ": limits.thrust_min = ", thrust_min_mps2,
                           " must be below limits.thrust_max = ", thrust_max_mps2, " m/s^2");
  return Status::Ok();
}

Expected<VehicleConfig> load_vehicle_config(const std::string& path) {
  auto root = ConfigNode::load_file(path);
  if (!root) return root.status();
  VehicleConfig v;
  const ConfigNode& c = *root;
  TN_RETURN_IF_ERROR(c.get("body.radius", v.radius_m, Range::OpenClosed(0.02, 5), "m"));
  TN_RETURN_IF_ERROR(c.get("body.half_height", v.half_height_m, Range::OpenClosed(0.01, 5), "m"));
  TN_RETURN_IF_ERROR(c.get("mass", v.mass_kg, Range::OpenClosed(0, 100), "kg"));
  TN_RETURN_IF_ERROR(c.get("inertia", v.inertia_kgm2, Range::OpenClosed(0, 100), "kg*m^2"));
  TN_RETURN_IF_ERROR(c.get("limits.thrust_min", v.thrust_min_mps2, Range::ClosedOpen(0, 10 * kGravity), "m/s^2"));
  TN_RETURN_IF_ERROR(
      c.get("limits.thrust_max", v.thrust_max_mps2, Range::OpenClosed(kGravity, 10 * kGravity), "m/s^2"));
  TN_RETURN_IF_ERROR(c.get("limits.body_rate_max", v.body_rate_max_radps, Range::OpenClosed(0, 30), "rad/s"));
  TN_RETURN_IF_ERROR(c.get("limits.v_max", v.v_max_mps, Range::OpenClosed(0, 30), "m/s"));
  TN_RETURN_IF_ERROR(c.get("limits.a_max", v.a_max_mps2, Range::OpenClosed(0, 100), "m/s^2"));
  TN_RETURN_IF_ERROR(c.get("limits.j_max", v.j_max_mps3, Range::OpenClosed(0, 2000), "m/s^3"));
  TN_RETURN_IF_ERROR(c.get("limits.tilt_max", v.tilt_max_deg, Range::Open(0, 90), "deg"));
  TN_RETURN_IF_ERROR(c.get("dynamics.motor_time_constant", v.motor_time_constant_s, Range::Closed(0, 0.5), "s"));
  TN_RETURN_IF_ERROR(c.get("dynamics.drag", v.drag_coeff_per_s, Range::Closed(0, 5), "1/s"));
  TN_RETURN_IF_ERROR(c.finish());
  TN_RETURN_IF_ERROR(v.validate(path));
  return v;
}

std::string find_repo_file(const std::string& relative) {
  namespace fs = std::filesystem;
  std::vector<fs::path> starts;
  std::error_code ec;
  starts.push_back(fs::current_path(ec));
  char buf[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n > 0) {
    buf[n] = '\0';
    starts.push_back(fs::path(buf).parent_path());
  }
  for (fs::path dir : starts) {
    for (int i = 0; i < 6 && !dir.empty(); ++i) {
      const fs::path candidate = dir / relative;
      if (fs::exists(candidate, ec)) return candidate.string();
      if (dir == dir.parent_path()) break;
      dir = dir.parent_path();
    }
  }
  return "";
}

std::string default_vehicle_config_path() {
  if (const char* env = std::getenv("TN_VEHICLE"); env && *env) return env;
  const std::string found = find_repo_file("config/vehicle.yaml");
  return found.empty() ? "config/vehicle.yaml" : found;
}

}  // namespace tn

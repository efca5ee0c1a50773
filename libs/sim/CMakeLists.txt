# tn::sim — the bench simulator's physics and sensor models: rigid-body quadrotor (RK4), mesh BVH
# (ray casts, exact ellipsoid contact), Mid360-like LiDAR, IMU, LiDAR-inertial-like odometry and the
# Simulator that owns them on one sim clock. Pure library: no DDS, deterministic (seeded).
tn_add_library(sim
  SOURCES src/quadrotor.cpp src/raycast.cpp src/lidar.cpp src/imu.cpp src/odometry.cpp src/world_sim.cpp
          src/driver_core.cpp src/driver_loop.cpp
  PUBLIC_DEPS tn::core tn::map Eigen3::Eigen)

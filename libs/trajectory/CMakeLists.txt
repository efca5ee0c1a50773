tn_add_library(trajectory
  SOURCES src/trajectory.cpp
  PUBLIC_DEPS tn::core Eigen3::Eigen)

tn_add_library(map
  SOURCES src/voxel_grid.cpp
  PUBLIC_DEPS tn::core Eigen3::Eigen)

tn_add_library(map
  SOURCES src/voxel_grid.cpp src/point_index.cpp
  PUBLIC_DEPS tn::core Eigen3::Eigen)

# tn::map — voxel grids, the dual-resolution map, point index, meshes (STL), writing PCD files and
# the world generators. No PCL (reading PCD is tn::mapio), no DDS.
tn_add_library(map
  SOURCES src/voxel_grid.cpp src/point_index.cpp src/file_util.cpp src/mesh.cpp src/pcd.cpp src/dual_map.cpp src/world.cpp src/occupancy.cpp src/planning_map.cpp
  PUBLIC_DEPS tn::core Eigen3::Eigen)

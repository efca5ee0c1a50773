# tn::map — voxel grids, the dual-resolution map, point index, meshes (STL), PCD files and the
# world generators. PCL is confined to src/pcd.cpp. No DDS here.
tn_add_library(map
  SOURCES src/voxel_grid.cpp src/point_index.cpp src/file_util.cpp src/mesh.cpp src/pcd.cpp src/dual_map.cpp src/world.cpp src/occupancy.cpp src/planning_map.cpp
  PUBLIC_DEPS tn::core Eigen3::Eigen
  PRIVATE_DEPS ${PCL_LIBRARIES})
target_include_directories(tn_map SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(tn_map PRIVATE ${PCL_DEFINITIONS})

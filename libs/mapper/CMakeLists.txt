# tn::mapper — tn-mapper's core without transport: odometry pose buffer, LiDAR extrinsic, the
# sliding occupancy map fed scan by scan (apps/tn-mapper wires it to DDS).
tn_add_library(mapper
  SOURCES src/mapper_core.cpp src/mapper_node.cpp
  PUBLIC_DEPS tn::map tn::core Eigen3::Eigen)

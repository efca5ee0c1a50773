tn_add_library(corridor
  SOURCES src/polytope.cpp src/lp.cpp src/corridor.cpp
  PUBLIC_DEPS tn::geometry tn::map tn::core Eigen3::Eigen)

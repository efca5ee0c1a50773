tn_add_library(optim
  SOURCES src/banded.cpp src/minco.cpp src/flatness.cpp src/polytope.cpp src/optimizer.cpp
  PUBLIC_DEPS tn::geometry tn::core tn::trajectory Eigen3::Eigen)

# tn::geometry — the one convex-polytope type {x | A x <= b} shared by the corridor generator and
# the optimiser (and whatever else needs half-spaces). Header + a few functions; Eigen only.
tn_add_library(geometry
  SOURCES src/polytope.cpp
  PUBLIC_DEPS tn::core Eigen3::Eigen)

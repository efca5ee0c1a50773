tn_add_library(search
  SOURCES src/astar.cpp src/mr_search.cpp src/options.cpp
  PUBLIC_DEPS tn::map tn::core Eigen3::Eigen Threads::Threads)

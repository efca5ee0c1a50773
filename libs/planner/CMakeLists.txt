tn_add_library(planner
  SOURCES src/planner.cpp src/helpers.cpp src/goal_search.cpp src/stage_decompose.cpp src/stage_se3.cpp src/stage_r3.cpp
          src/stage_refine.cpp src/baselines.cpp src/baseline_han.cpp src/baseline_liu.cpp src/baseline_options.cpp src/options.cpp src/segments.cpp src/line_seed.cpp
          src/receding.cpp src/planner_node.cpp src/planner_daemon.cpp src/mission_check.cpp
  PUBLIC_DEPS tn::core tn::map tn::search tn::corridor tn::trajectory tn::optim tn::verify Threads::Threads)

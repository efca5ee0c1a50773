# tn-planner: thin DDS shell over tn::planner::RecedingPlanner (libs/planner/src/receding.cpp).
if(TARGET tn_transport AND TARGET tn_planner)
  tn_add_executable(tn-planner SOURCES main.cpp
                    DEPS tn::node tn::planner tn::transport)
  target_include_directories(tn-planner PRIVATE ${PROJECT_SOURCE_DIR}/apps/tn)
endif()

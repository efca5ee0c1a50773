# tn-planner: thin DDS shell over tn::planner::PlannerNode and planner_daemon.hpp, inside a
# tn::node::App (planner_msgs.hpp: the message conversions).
if(TARGET tn_transport AND TARGET tn_planner)
  tn_add_executable(tn-planner SOURCES main.cpp DEPS tn::node tn::planner tn::transport)
endif()

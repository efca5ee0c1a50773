# tn-planner: thin DDS shell over tn::planner::RecedingPlanner (libs/planner/src/receding.cpp).
if(TARGET tn_transport AND TARGET tn_planner)
  tn_add_executable(tn-planner SOURCES main.cpp ${PROJECT_SOURCE_DIR}/apps/tn/args.cpp
                    DEPS tn::planner tn::transport)
  target_include_directories(tn-planner PRIVATE ${PROJECT_SOURCE_DIR}/apps/tn)
  if(TARGET PkgConfig::SYSTEMD)  # sd_notify READY / WATCHDOG / STOPPING
    target_link_libraries(tn-planner PRIVATE PkgConfig::SYSTEMD)
    target_compile_definitions(tn-planner PRIVATE TN_HAVE_SYSTEMD=1)
  endif()
endif()

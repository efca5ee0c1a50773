# tn-tracker: Supervisor + MPC (tn::control::TrackerCore) at 100 Hz of the tn clock, over DDS.
tn_add_executable(tn-tracker SOURCES main.cpp ${PROJECT_SOURCE_DIR}/apps/tn/args.cpp
                  DEPS tn::control tn::transport)
target_include_directories(tn-tracker PRIVATE ${PROJECT_SOURCE_DIR}/apps/tn)

# tn-driver: the LiDAR/IMU shim; backend `sim` runs tn::sim (DriverCore) paced against the steady clock.
tn_add_executable(tn-driver SOURCES main.cpp ${PROJECT_SOURCE_DIR}/apps/tn/args.cpp
                  DEPS tn::sim tn::transport tn::map)
target_include_directories(tn-driver PRIVATE ${PROJECT_SOURCE_DIR}/apps/tn)

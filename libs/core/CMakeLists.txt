tn_add_library(core
  SOURCES src/status.cpp src/config.cpp src/vehicle.cpp src/clock.cpp src/log.cpp src/realtime.cpp
          src/file_watch.cpp src/json_write.cpp src/fields.cpp src/args.cpp
  PUBLIC_DEPS Eigen3::Eigen Threads::Threads
  PRIVATE_DEPS yaml-cpp)

tn_add_gtest(test_core SOURCES test_status.cpp test_config.cpp test_vehicle.cpp test_clock.cpp test_log.cpp DEPS tn::core)

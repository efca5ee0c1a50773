find_package(nlohmann_json 3.2 REQUIRED)  # the reader the writer's output must parse with
tn_add_gtest(test_core SOURCES test_status.cpp test_config.cpp test_vehicle.cpp test_clock.cpp test_log.cpp
             test_json_write.cpp test_fields.cpp DEPS tn::core nlohmann_json::nlohmann_json)

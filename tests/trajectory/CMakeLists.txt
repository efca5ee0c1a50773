tn_add_gtest(test_trajectory_json SOURCES test_json.cpp DEPS tn::trajectory LABELS unit)
tn_add_gtest(test_trajectory_flatness SOURCES test_flatness.cpp DEPS tn::trajectory LABELS unit)
tn_add_gtest(test_trajectory_lqmt SOURCES test_lqmt.cpp DEPS tn::trajectory LABELS unit)
tn_add_gtest(test_trajectory_poly SOURCES test_poly.cpp DEPS tn::trajectory LABELS unit)

// The summary JSON (`FLY {...}`, summary.json): the keys scripts and tests read, in their order,
// valid JSON (nlohmann reads it back), missing numbers as null, strings escaped; and the CSVs.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tn/sitl/process.hpp"
#include "tn/sitl/summary.hpp"

namespace {

using namespace tn::sitl;

std::vector<std::string> keys(const nlohmann::ordered_json& j) {
  std::vector<std::string> out;
  for (auto it = j.begin(); it != j.end(); ++it) out.push_back(it.key());
  return out;
}

struct Summary : ::testing::Test {
  FlightScore score;
  Observation obs;
  RunFacts run;
  void SetUp() override {
    score.reached = true;
    score.contacts = 0;
    score.flight_s = 10.0;
    score.replans = 4;
    score.time_ratio = 2.0;
    score.tracking.gap_rms_m = 0.01234;
    score.offline.note = "ok";
    score.final_position = Eigen::Vector3d(1, 2, 3);
    obs.now = tn::s_to_ns(12.0);
    obs.hb_detail["tn-planner"] = "plans=4 \"quoted\"";
    run.stop = "goal reached";
    run.exit_codes = {{"tn-driver", 0}, {"tn-record", 0}};
    run.pids = {{"tn-driver", {11}}, {"tn-planner", {12, 13}}};
    run.shm_files = {"/dev/shm/fastrtps_a"};
    FaultEvent e;
    e.action = FaultAction::kKill;
    e.daemon = "tn-planner";
    e.index = 1;
    e.t_s = 2.0;
    e.back_s = 3.5;
    e.tracker_modes = {"follow", "hover"};
    run.faults = {e};
  }
};

TEST_F(Summary, KeysInTheirOrder) {
  const std::string text = summary_json(score, obs, run);
  // demo.sh and the tests match this prefix and `"key": value` pairs.
  EXPECT_EQ(text.rfind("{\"reached\": true, \"contacts\": 0, \"gap_rms_error_m\": 0.0123, ", 0), 0u) << text;
  const auto j = nlohmann::ordered_json::parse(text);
  const std::vector<std::string> expected = {"reached",
                                             "contacts",
                                             "gap_rms_error_m",
                                             "replans",
                                             "replan_median_ms",
                                             "flight_time_s",
                                             "replan_rate_hz",
                                             "plan_failures",
                                             "attempt_median_ms",
                                             "offline_duration_s",
                                             "offline_length_m",
                                             "flown_length_m",
                                             "time_ratio",
                                             "length_ratio",
                                             "progress_reversals",
                                             "recoveries",
                                             "attempt_success_rate",
                                             "offline_plan",
                                             "stage_median_ms",
                                             "rms_error_m",
                                             "gap_max_error_m",
                                             "gap_samples",
                                             "goal_distance_m",
                                             "first_plan_sim_s",
                                             "first_wall_scan_sim_s",
                                             "first_wall_points",
                                             "start_wall_distance_m",
                                             "sim_time_s",
                                             "wall_time_s",
                                             "stop",
                                             "load",
                                             "exit_codes",
                                             "final_position",
                                             "maps_received",
                                             "map_gap_max_s",
                                             "plan_samples",
                                             "plan_samples_unseen",
                                             "plans_unseen",
                                             "plan_samples_occupied",
                                             "plan_samples_outside_map",
                                             "pids",
                                             "restarts",
                                             "heartbeat_detail",
                                             "shm_files",
                                             "shm_files_killed",
                                             "faults"};
  EXPECT_EQ(keys(j), expected);
  EXPECT_EQ(keys(j["stage_median_ms"]),
            (std::vector<std::string>{"lqmt", "search", "corridor", "se3", "r3", "verify", "refine"}));
  ASSERT_EQ(j["faults"].size(), 1u);
  EXPECT_EQ(keys(j["faults"][0]),
            (std::vector<std::string>{"action", "daemon", "index", "t_s", "speed_mps", "exit_code", "restarted_s",
                                      "back_s", "retries", "plans_while_down", "tracker_modes"}));
}

TEST_F(Summary, Values) {
  const auto j = nlohmann::json::parse(summary_json(score, obs, run));
  EXPECT_EQ(j["reached"], true);
  EXPECT_DOUBLE_EQ(j["time_ratio"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(j["replan_rate_hz"].get<double>(), 0.4);
  EXPECT_TRUE(j["length_ratio"].is_null());  // NaN
  EXPECT_DOUBLE_EQ(j["sim_time_s"].get<double>(), 12.0);
  EXPECT_EQ(j["stop"], "goal reached");
  EXPECT_EQ(j["heartbeat_detail"]["tn-planner"], "plans=4 \"quoted\"");
  EXPECT_EQ(j["exit_codes"]["tn-record"], 0);
  EXPECT_EQ(j["pids"]["tn-planner"], nlohmann::json::array({12, 13}));
  EXPECT_EQ(j["restarts"]["tn-planner"], 1);
  EXPECT_EQ(j["restarts"]["tn-driver"], 0);
  EXPECT_EQ(j["final_position"], nlohmann::json::array({1.0, 2.0, 3.0}));
  EXPECT_EQ(j["shm_files"], nlohmann::json::array({"/dev/shm/fastrtps_a"}));
  EXPECT_TRUE(j["shm_files_killed"].empty());
  const auto& f = j["faults"][0];
  EXPECT_EQ(f["action"], "kill");
  EXPECT_TRUE(f["restarted_s"].is_null());  // never restarted (-1)
  EXPECT_DOUBLE_EQ(f["back_s"].get<double>(), 3.5);
  EXPECT_EQ(f["tracker_modes"], nlohmann::json::array({"follow", "hover"}));
}

TEST(SummaryFiles, CsvHeadersAndRows) {
  const auto dir = std::filesystem::path(::testing::TempDir()) / ("tn_sitl_csv_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  StatusRow r;
  r.plan_id = 7;
  r.state = 2;
  r.total = 0.0125;
  r.reason = "a, b\nc";
  ASSERT_TRUE(write_status_csv(dir / "status.csv", {r}).ok());
  const std::string status = Process::slurp((dir / "status.csv").string());
  EXPECT_EQ(status.substr(0, status.find('\n')),
            "plan_id,state,t,lqmt_s,search_s,corridor_s,se3_s,r3_s,verify_s,refine_s,total_s,segments,se3_segments,"
            "recovery,reason");
  EXPECT_NE(status.find("\n7,2,0.0000,"), std::string::npos) << status;
  EXPECT_NE(status.find(",0.012500,0,0,,a; b c\n"), std::string::npos) << status;
  TrackedSample t;
  t.truth.t = tn::s_to_ns(1.5);
  t.truth.p = Eigen::Vector3d(1, 2, 3);
  t.in_gap = true;
  ASSERT_TRUE(write_truth_csv(dir / "truth.csv", {t}).ok());
  EXPECT_EQ(Process::slurp((dir / "truth.csv").string()),
            "t,x,y,z,vx,vy,vz,rx,ry,rz,in_gap\n1.5000,1.0000,2.0000,3.0000,0.000,0.000,0.000,nan,nan,nan,1\n");
  std::filesystem::remove_all(dir);
}

}  // namespace

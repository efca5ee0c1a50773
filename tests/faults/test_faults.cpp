// Fault tests (issue 8) and the live mission-file change: the four daemons fly a simple world in
// SITL as real processes (`tn fly`, SHM-only DDS, a test-unique domain) while this test injects
// faults. The world is the generator's maze with ONE wall and a 10 m free corridor before it; every
// goal is in that corridor, so no flight depends on threading a narrow gap. The LiDAR (and the
// mapper's no-return clearing) reach 5 m, so the map grows as the vehicle flies and "space the
// planner has not seen" exists ahead of it all the time. The planner's horizon is 3 m (a test copy
// of planner_node.yaml), so every committed plan stops at most ~3 m ahead: a dead planner makes
// the vehicle stop (the tracker follows the last plan to its end or brakes), and it only gets on
// when a planner is back.
// Each case prints what was injected and what survived as a table; every case also checks the
// final SIGTERM: each daemon exits 0 and (shared-memory cases) none of its own /dev/shm/fastrtps_*
// files is left. The cases that SIGKILL a daemon run over UDP loopback (threadneedle-udp.xml, a
// test-unique domain as well): with Fast DDS 2.9's shared memory a planner restarted after a
// SIGKILL stayed deaf for good (eProsima/Fast-DDS #5469).
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "summary_json.hpp"

namespace tn::itest {
namespace {

namespace fs = std::filesystem;
using Steady = std::chrono::steady_clock;

std::string slurp(const fs::path& p) { return ChildProcess::slurp(p.string()); }

/// The number after `key` in a heartbeat detail string ("odom_invalid 12", "odom_invalid=12").
double detail_number(const std::string& detail, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(detail, m, std::regex(key + "[ =]([0-9]+)"))) return std::nan("");
  return std::stod(m[1]);
}

std::string replace_line(std::string text, const std::string& old_line, const std::string& new_line) {
  const auto k = text.find(old_line);
  EXPECT_NE(k, std::string::npos) << "no line '" << old_line << "'";
  if (k != std::string::npos) text.replace(k, old_line.size(), new_line);
  return text;
}

/// The whole line of `text` that contains `key` (empty if none).
std::string line_with(const std::string& text, const std::string& key) {
  const std::size_t k = text.find(key);
  if (k == std::string::npos) return "";
  const std::size_t nl = text.rfind('\n', k);
  const std::size_t b = nl == std::string::npos ? 0 : nl + 1;
  const std::size_t e = text.find('\n', k);
  return text.substr(b, e == std::string::npos ? std::string::npos : e - b);
}

void write_file(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

/// Replaces the file atomically (write a copy, rename over it: what editors do).
void write_atomic(const fs::path& p, const std::string& text) {
  fs::path tmp = p;
  tmp += ".tmp";
  std::ofstream(tmp) << text;
  fs::rename(tmp, p);
}

struct Row {
  std::string injected, survived;
};
void print_table(const std::string& title, const std::vector<Row>& rows) {
  std::size_t w = 8;
  for (const auto& r : rows) w = std::max(w, r.injected.size());
  std::printf("\n%s\n| %-*s | %s\n|-%s-|-%s\n", title.c_str(), static_cast<int>(w), "injected", "what survived",
              std::string(w, '-').c_str(), std::string(40, '-').c_str());
  for (const auto& r : rows) std::printf("| %-*s | %s\n", static_cast<int>(w), r.injected.c_str(), r.survived.c_str());
  std::printf("\n");
  std::fflush(stdout);
}

class FaultFlight : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::path(::testing::TempDir()) /
           (std::string("tn-fault-") + info->test_suite_name() + "-" + info->name() + "-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    repo_ = TN_SOURCE_DIR;
    ::setenv("TN_DDS_PROFILE", (repo_ / "config/dds/threadneedle-shm.xml").c_str(), 1);
    // A domain of its own (several cases may run in one process: no two share one).
    static int cases = 0;
    ::setenv("TN_DDS_DOMAIN", std::to_string(10 + (::getpid() + 37 * cases++) % 120).c_str(), 1);
    // One wall, 10 m of free corridor (4 m wide, 3 m high) before it.
    write_file(dir_ / "world.cfg.yaml", "walls: 1\nstart_before: 10.0\nhalf_width: 2.0\n");
    ChildProcess gen({TN_TOOL, "world", "maze", "--seed", "0", "--config", (dir_ / "world.cfg.yaml").string(), "--out",
                      (dir_ / "world").string()},
                     (dir_ / "world.out").string(), (dir_ / "world.err").string());
    ASSERT_EQ(gen.wait(60), 0) << gen.err();
    std::smatch m;
    const std::string yaml = slurp(dir_ / "world.yaml");
    ASSERT_TRUE(std::regex_search(yaml, m, std::regex("start: \\[([-0-9.e]+), ([-0-9.e]+), ([-0-9.e]+)\\]"))) << yaml;
    start_ = {std::stod(m[1]), std::stod(m[2]), std::stod(m[3])};
    // Sensing reaches 5 m: the map grows as the vehicle flies.
    write_file(dir_ / "driver.yaml",
               replace_line(slurp(repo_ / "config/driver.yaml"), "range_max: 40.0", "range_max: 5.0"));
    write_file(dir_ / "mapper.yaml",
               replace_line(slurp(repo_ / "config/mapper.yaml"), "range_cap: 20.0", "range_cap: 5.0"));
    // Short plans (a 3 m horizon), and mission bounds: the corridor.
    std::string node = slurp(repo_ / "config/planner_node.yaml");
    node = replace_line(node, "planner_config: config/planner.yaml",
                        "planner_config: " + (repo_ / "config/planner.yaml").string());
    node = replace_line(node, "  horizon: 15.0", "  horizon: 3.0");
    node += tn_str("mission_bounds:\n  min: [", start_[0] - 1.0, ", -2.5, 0.3]\n  max: [", start_[0] + 9.5,
                   ", 2.5, 2.7]\n");
    write_file(dir_ / "planner_node.yaml", node);
  }

  /// The daemons talk over UDP loopback only (tests/faults/threadneedle-udp.xml): for the cases that
  /// SIGKILL a daemon, since Fast DDS 2.9's shared memory does not recover from it (see the file).
  void use_udp() {
    udp_ = true;
    ::setenv("TN_DDS_PROFILE", (repo_ / "tests/faults/threadneedle-udp.xml").c_str(), 1);
  }

  template <typename... A>
  static std::string tn_str(const A&... a) {
    std::ostringstream os;
    (os << ... << a);
    return os.str();
  }

  std::string mission_text(double dx, double dy, double dz, int id = 1) const {
    return tn_str("name: fault-test\nid: ", id, "\ngoal_radius: 0.3\nwaypoints:\n  - {p: [", start_[0] + dx, ", ",
                  start_[1] + dy, ", ", start_[2] + dz, "]}\n");
  }

  /// Runs `tn fly` with `extra` arguments; `during` is called every 50 ms with the sim time of the
  /// newest progress line (and returns false to stop calling it). Returns the FLY json.
  std::string fly(const std::vector<std::string>& extra, double timeout_sim_s, double wall_limit_s,
                  const std::function<bool(double sim_s)>& during = {}) {
    std::vector<std::string> a = {TN_TOOL,
                                  "fly",
                                  "--world",
                                  (dir_ / "world.stl").string(),
                                  "--mission",
                                  (dir_ / "mission.yaml").string(),
                                  "--driver-config",
                                  (dir_ / "driver.yaml").string(),
                                  "--mapper-config",
                                  (dir_ / "mapper.yaml").string(),
                                  "--planner-node-config",
                                  (dir_ / "planner_node.yaml").string(),
                                  "--out",
                                  (dir_ / "fly").string(),
                                  "--timeout-s",
                                  std::to_string(timeout_sim_s),
                                  "--bin",
                                  TN_BIN_DIR};
    a.insert(a.end(), extra.begin(), extra.end());
    ChildProcess p(a, (dir_ / "fly.out").string(), (dir_ / "fly.err").string());
    EXPECT_TRUE(p.started());
    const auto t0 = Steady::now();
    bool calling = static_cast<bool>(during);
    std::optional<int> code;
    while (!(code = p.wait(0.05))) {
      if (std::chrono::duration<double>(Steady::now() - t0).count() > wall_limit_s) {
        ADD_FAILURE() << "tn fly still running after " << wall_limit_s << " s wall: SIGTERM";
        p.signal(SIGTERM);
        code = p.wait(30);
        break;
      }
      if (calling) calling = during(sim_time(p.out()));
    }
    fly_code_ = code.value_or(-1);
    fly_out_ = p.out();
    std::smatch m;
    if (!std::regex_search(fly_out_, m, std::regex("FLY (\\{.*\\})"))) {
      ADD_FAILURE() << "no FLY line:\n" << fly_out_ << p.err();
      return "{}";
    }
    // The daemons' own shared memory must be gone now that tn fly (and every daemon) has exited.
    const std::string js = m[1];
    shm_files_ = json_strings(json_raw(js, "shm_files", '[', ']'));
    const auto killed = json_strings(json_raw(js, "shm_files_killed", '[', ']'));
    for (const auto& f : killed)
      if (fs::exists(f)) ++shm_killed_left_;
    // A port file (fastrtps_port<N>) is reference-counted by every process that opened it; one
    // opened by a SIGKILLed peer is never released, so after a kill such ports outlive their
    // owner's clean exit: counted apart. Segments (fastrtps_<id>, _el) are the owner's alone.
    for (const auto& f : shm_files_) {
      if (!fs::exists(f) || std::find(killed.begin(), killed.end(), f) != killed.end()) continue;
      if (!killed.empty() && f.find("/fastrtps_port") != std::string::npos)
        ++shm_ports_pinned_;
      else
        shm_left_.push_back(f);
    }
    return js;
  }

  /// Sim time of the last "fly: wall ... sim X s" progress line (-1 before the first).
  static double sim_time(const std::string& out) {
    double t = -1;
    const std::regex re("sim +([0-9.]+) s");
    for (auto it = std::sregex_iterator(out.begin(), out.end(), re); it != std::sregex_iterator(); ++it)
      t = std::stod((*it)[1]);
    return t;
  }

  /// The checks every flight must pass; returns the SIGTERM row of the table.
  Row common_checks(const std::string& js) {
    EXPECT_EQ(json_number(js, "contacts"), 0) << slurp(dir_ / "fly/tn-driver.log").substr(0, 3000);
    EXPECT_GT(json_number(js, "plan_samples"), 0);
    EXPECT_EQ(json_number(js, "plan_samples_unseen"), 0) << "a plan went into space no recent map had seen";
    EXPECT_EQ(json_number(js, "plan_samples_occupied"), 0) << "a plan went through an occupied cell";
    const std::string codes = json_raw(js, "exit_codes", '{', '}');
    for (const char* d : {"tn-driver", "tn-mapper", "tn-planner", "tn-tracker"})
      EXPECT_NE(codes.find(tn_str("\"", d, "\": 0")), std::string::npos)
          << d << " did not exit 0 on SIGTERM: " << codes;
    if (udp_)
      EXPECT_TRUE(shm_files_.empty()) << "UDP only, yet the daemons own shared memory";
    else
      EXPECT_GE(shm_files_.size(), 4u) << "each daemon owns DDS shared-memory files";
    EXPECT_TRUE(shm_left_.empty()) << shm_left_.size() << " of the daemons' /dev/shm files left, e.g. "
                                   << (shm_left_.empty() ? "" : shm_left_[0]);
    if (udp_)
      return {"SIGTERM to all four at the end", tn_str("exit codes ", codes, " (UDP profile: no shared memory)")};
    return {"SIGTERM to all four at the end", tn_str("exit codes ", codes, "; ", shm_files_.size(),
                                                     " own /dev/shm/fastrtps_* files, ", shm_left_.size(), " left")};
  }

  std::string flight_row(const std::string& js) const {
    return tn_str("reached ", json_number(js, "reached") ? "yes" : "NO", ", contacts ", json_number(js, "contacts"),
                  ", flight ", json_number(js, "flight_time_s"), " s sim, ", json_number(js, "replans"),
                  " plans, unseen/occupied plan samples ", json_number(js, "plan_samples_unseen"), "/",
                  json_number(js, "plan_samples_occupied"), " of ", json_number(js, "plan_samples"));
  }

  fs::path dir_, repo_;
  std::array<double, 3> start_{};
  int fly_code_ = -1;
  std::string fly_out_;
  std::vector<std::string> shm_files_, shm_left_;
  int shm_killed_left_ = 0;
  int shm_ports_pinned_ = 0;
  bool udp_ = false;  // port files kept by a SIGKILLed peer's reference  // files of SIGKILLed instances still
                      // there (expected: `fastdds shm clean`)
};

// ---------------------------------------------------------------------------------------------
// The planner watches its mission file: an edit mid-flight redirects the vehicle in the same
// process; broken edits are rejected with one line naming file:line and field, the flight goes on.
using MissionFile = FaultFlight;
TEST_F(MissionFile, EditMidFlightRedirectsWithoutRestartAndBadEditsAreRejected) {
  const fs::path mission = dir_ / "mission.yaml";
  write_file(mission, mission_text(8.0, 0.0, 0.0));  // goal A: 8 m ahead
  const std::array<double, 3> goal_b = {start_[0] + 3.0, start_[1] - 0.8, start_[2] - 0.3};
  const fs::path plog = dir_ / "fly/tn-planner.log";
  struct Edit {
    std::string what, text, expect;  // expect: the log must show this (rejection) or the applied line
    bool atomic;
  };
  const std::vector<Edit> edits = {
      {"malformed YAML (an unclosed flow sequence)", "name: broken\nid: 2\nwaypoints:\n  - {p: [1.0, 2.0\n",
       "mission.yaml:5: malformed YAML", false},
      {"unknown key 'speed' (line 3)", "name: typo\nid: 2\nspeed: 3\nwaypoints:\n  - {p: [5.0, 0.0, 1.5]}\n",
       "mission.yaml:3: unknown key 'speed'", true},
      {"speed_limit 50 m/s out of range (line 2)",
       "name: fast\nspeed_limit: 50\nwaypoints:\n  - {p: [5.0, 0.0, 1.5]}\n", "mission.yaml:2: speed_limit", false},
      {"waypoint inside the side wall (line 4)",
       tn_str("name: wall\nid: 2\nwaypoints:\n  - {p: [", start_[0] + 2.0, ", 1.95, ", start_[2], "]}\n"),
       tn_str("mission.yaml:4: waypoints[0].p = (", start_[0] + 2.0, ", 1.95, ", start_[2],
              ") is inside a known obstacle"),
       true},
      {"waypoint outside the mission bounds (line 4)",
       tn_str("name: high\nid: 2\nwaypoints:\n  - {p: [", start_[0] + 2.0, ", 0.0, 2.9]}\n"),
       tn_str("mission.yaml:4: waypoints[0].p = (", start_[0] + 2.0, ", 0, 2.9) is outside the mission bounds"), false},
      {"goal B (3 m ahead, 0.8 m right, 0.3 m down), written and renamed",
       tn_str("name: goal-b\nid: 2\nwaypoints:\n  - {p: [", goal_b[0], ", ", goal_b[1], ", ", goal_b[2], "]}\n"),
       "changed: applied mission 'goal-b'", true},
  };
  // One edit at a time: write it, wait for the planner's next "mission file ..." line, check it.
  auto verdicts = [](const std::string& log) {
    std::vector<std::string> out;
    for (std::size_t k = log.find("tn-planner: mission file "); k != std::string::npos;
         k = log.find("tn-planner: mission file ", k + 1))
      out.push_back(line_with(log.substr(k), "tn-planner: mission file "));
    return out;
  };
  std::size_t next = 0, seen = 0;
  double edit_deadline = 0;
  std::vector<Row> rows;
  std::string failure;
  const std::string js = fly({}, 60, 170, [&](double sim) {
    if (sim < 1.0) return true;  // mid-flight
    if (next > 0) {
      const Edit& e = edits[next - 1];
      const auto v = verdicts(slurp(plog));
      if (v.size() <= seen) {
        if (sim < edit_deadline) return true;
        failure = tn_str("no verdict in the planner log after: ", e.what);
        return false;
      }
      seen = v.size();
      const std::string& line = v.back();
      if (line.find(e.expect) == std::string::npos) {
        failure = tn_str("after '", e.what, "' the planner said: ", line, " (expected '", e.expect, "')");
        return false;
      }
      const auto k = line.find("mission.yaml");
      rows.push_back({e.what, tn_str(line.substr(0, 60), " ...", k == std::string::npos ? "" : line.substr(k, 130))});
    }
    if (next == edits.size()) return false;
    const Edit& e = edits[next++];
    if (e.atomic)
      write_atomic(mission, e.text);
    else
      write_file(mission, e.text);
    edit_deadline = sim + 4.0;
    return true;
  });
  EXPECT_TRUE(failure.empty()) << failure << "\n" << slurp(plog).substr(0, 6000);
  EXPECT_EQ(next, edits.size());
  const std::string log = slurp(plog);
  // Every rejection is one line naming the file, and the mission went on untouched.
  std::size_t rejected = 0;
  for (std::size_t k = log.find("mission file change rejected"); k != std::string::npos;
       k = log.find("mission file change rejected", k + 1)) {
    ++rejected;
    const std::string line = log.substr(k, log.find('\n', k) - k);
    EXPECT_NE(line.find("mission.yaml:"), std::string::npos) << line;
    EXPECT_NE(line.find("the running mission 'fault-test' goes on"), std::string::npos) << line;
  }
  EXPECT_EQ(rejected, 5u) << log.substr(0, 4000);
  // Redirected to goal B, by the same planner process.
  const auto pids = json_raw(js, "pids", '{', '}');
  EXPECT_TRUE(std::regex_search(pids, std::regex("\"tn-planner\": \\[[0-9]+\\]"))) << "planner restarted: " << pids;
  EXPECT_EQ(json_number(js, "reached"), 1) << fly_out_;
  std::smatch fp;
  const std::string fpos = json_raw(js, "final_position", '[', ']');
  ASSERT_TRUE(std::regex_search(fpos, fp, std::regex("\\[([-0-9.]+), ([-0-9.]+), ([-0-9.]+)\\]"))) << js;
  const double dist_b =
      std::hypot(std::stod(fp[1]) - goal_b[0], std::stod(fp[2]) - goal_b[1], std::stod(fp[3]) - goal_b[2]);
  EXPECT_LT(dist_b, 0.4) << "final position " << fpos << " is not at goal B";
  rows.push_back(
      {"(result)", tn_str("planner pid unchanged ", pids, "; at goal B within ", dist_b, " m; ", flight_row(js))});
  rows.push_back(common_checks(js));
  print_table(tn_str("Live mission-file changes (tn-planner watches ", mission.string(), ")"), rows);
}

// ---------------------------------------------------------------------------------------------
// Fault events of the FLY json.
struct Event {
  std::string action, daemon;
  int index = 0;
  double t = NAN, speed = NAN, restarted = NAN, back = NAN;
  int exit_code = -1;
  double plans_while_down = 0;
  int retries = 0;
  std::string modes;
};
std::vector<Event> events_of(const std::string& js) {
  std::vector<Event> out;
  const std::string arr = json_raw(js, "faults", '[', ']');
  const std::regex re(
      "\\{\"action\": \"([a-z]+)\", \"daemon\": \"([a-z-]+)\", \"index\": ([0-9]+), \"t_s\": ([-0-9.a-z]+), "
      "\"speed_mps\": ([-0-9.a-z]+), \"exit_code\": (-?[0-9]+), \"restarted_s\": ([-0-9.a-z]+), "
      "\"back_s\": ([-0-9.a-z]+), \"retries\": ([0-9]+), \"plans_while_down\": ([0-9]+), "
      "\"tracker_modes\": \\[([^\\]]*)\\]\\}");
  auto num = [](const std::string& v) { return v == "null" ? NAN : std::stod(v); };
  for (auto it = std::sregex_iterator(arr.begin(), arr.end(), re); it != std::sregex_iterator(); ++it) {
    const auto& m = *it;
    Event e;
    e.action = m[1];
    e.daemon = m[2];
    e.index = std::stoi(m[3]);
    e.t = num(m[4]);
    e.speed = num(m[5]);
    e.exit_code = std::stoi(m[6]);
    e.restarted = num(m[7]);
    e.back = num(m[8]);
    e.retries = std::stoi(m[9]);
    e.plans_while_down = std::stod(m[10]);
    for (const auto& x : json_strings(m[11])) {
      if (!e.modes.empty()) e.modes += ',';
      e.modes += x;
    }
    out.push_back(e);
  }
  return out;
}

std::string heartbeat_of(const std::string& js, const std::string& node) {
  std::smatch m;
  const std::string hb = json_raw(js, "heartbeat_detail", '{', '}');
  if (!std::regex_search(hb, m, std::regex("\"" + node + "\": \"([^\"]*)\""))) return "";
  return m[1];
}

/// The last `TAG {...}` summary line a daemon printed at exit.
std::string summary_line(const fs::path& log, const std::string& tag) {
  const std::string text = slurp(log);
  const auto k = text.rfind(tag + " {");
  return k == std::string::npos ? "" : text.substr(k + tag.size() + 1, text.find('\n', k) - k - tag.size() - 1);
}

using Faults = FaultFlight;

// SIGKILL the planner ten times over one flight, each time as soon as the previous restarted planner
// is back (its first plan); tn fly restarts it 0.2 s after it died. Over UDP (see use_udp).
TEST_F(Faults, PlannerKilledTenTimes) {
  use_udp();
  write_file(dir_ / "mission.yaml", mission_text(9.0, 0.0, 0.0));
  // Plans of at most 0.8 m: a killed planner's last plan takes the vehicle at most ~0.8 m on, so
  // ten kills (each right after the new planner's first plan) fit into the 9 m flight.
  write_file(dir_ / "planner_node.yaml",
             replace_line(slurp(dir_ / "planner_node.yaml"), "  horizon: 3.0", "  horizon: 0.8"));
  const std::string js = fly({"--fault", "kill:tn-planner@0.5x10/0"}, 90, 190);
  const auto ev = events_of(js);
  std::vector<Row> rows;
  ASSERT_EQ(ev.size(), 10u) << fly_out_;
  for (const Event& e : ev) {
    EXPECT_EQ(e.exit_code, 128 + SIGKILL);
    // Back = its first plan; the last one may find the vehicle already at the goal (goal reached, no plan).
    const bool last_at_goal = e.index == 10 && json_number(js, "reached") == 1;
    EXPECT_TRUE(std::isfinite(e.back) || last_at_goal) << "planner restart " << e.index << " never published a plan";
    EXPECT_EQ(e.plans_while_down, 0) << "a plan arrived while no planner ran";
    rows.push_back(
        {tn_str("SIGKILL tn-planner #", e.index, " at ", e.t, " s, ", e.speed, " m/s"),
         tn_str("restarted at ", e.restarted, " s",
                e.retries ? tn_str(" (", e.retries, " silent restart(s) killed and started again)") : "",
                std::isfinite(e.back) ? tn_str("; new plan after ", e.back - e.t, " s") : std::string("; goal reached"),
                "; tracker ", e.modes)});
  }
  EXPECT_TRUE(std::regex_search(json_raw(js, "restarts", '{', '}'), std::regex("\"tn-planner\": 10"))) << js;
  EXPECT_EQ(json_number(js, "reached"), 1) << fly_out_;
  rows.push_back({"(result)", flight_row(js)});
  rows.push_back(common_checks(js));
  print_table("Planner SIGKILLed ten times mid-flight (tn fly restarts it)", rows);
}

// The tracker SIGKILLed mid-flight and restarted: the driver's command failsafe brakes the vehicle
// to a hover (hover_hold 2 s in this test's driver.yaml) until the new tracker commands again.
// Over UDP like the other kill cases: over shared memory 1 of 8 repetitions aborted tn-driver with
// Fast DDS's "Interprocess mutex timeout ... owner died" (the killed tracker's lock).
TEST_F(Faults, TrackerKilledAndRestarted) {
  use_udp();
  write_file(dir_ / "mission.yaml", mission_text(8.0, 0.0, 0.0));
  write_file(dir_ / "driver.yaml", replace_line(slurp(dir_ / "driver.yaml"), "hover_hold: 0.5", "hover_hold: 2.0"));
  const std::string js = fly({"--fault", "kill:tn-tracker@1.5+0.1"}, 60, 150);
  const auto ev = events_of(js);
  std::vector<Row> rows;
  ASSERT_EQ(ev.size(), 1u) << fly_out_;
  EXPECT_EQ(ev[0].exit_code, 128 + SIGKILL);
  EXPECT_TRUE(std::isfinite(ev[0].back)) << "the tracker did not come back";
  const std::string driver = summary_line(dir_ / "fly/tn-driver.log", "DRIVER");
  EXPECT_GE(json_number(driver, "stale_episodes"), 1) << driver;
  // The restarted tracker converged: it joined the plan it found (or was on it), never tripped its
  // divergence guard, and tracked its reference within 25 cm (its TRACKER line at the final SIGTERM).
  const std::string tracker = summary_line(dir_ / "fly/tn-tracker.log", "TRACKER");
  EXPECT_EQ(json_number(tracker, "guard_trips"), 0) << tracker;
  EXPECT_LT(json_number(tracker, "max_tracking_error_m"), 0.25) << tracker;
  rows.push_back(
      {tn_str("SIGKILL tn-tracker at ", ev[0].t, " s, ", ev[0].speed, " m/s"),
       tn_str("restarted at ", ev[0].restarted, " s, heartbeat at ", ev[0].back, " s; driver failsafe stale episodes ",
              json_number(driver, "stale_episodes"), "; restarted tracker: joins ", json_number(tracker, "joins"),
              ", guard trips ", json_number(tracker, "guard_trips"), ", max tracking error ",
              json_number(tracker, "max_tracking_error_m"), " m")});
  EXPECT_EQ(json_number(js, "reached"), 1) << fly_out_;
  rows.push_back({"(result)", flight_row(js)});
  rows.push_back(common_checks(js));
  print_table("Tracker SIGKILLed and restarted mid-flight", rows);
}

// The mapper SIGKILLed mid-flight and restarted 3 s later (empty map again): no plan may reach
// into space no recent map has seen, so the planner stops extending while no map comes.
TEST_F(Faults, MapperKilledAndRestarted) {
  use_udp();
  write_file(dir_ / "mission.yaml", mission_text(8.0, 0.0, 0.0));
  const std::string js = fly({"--fault", "kill:tn-mapper@1.5+3"}, 60, 150);
  const auto ev = events_of(js);
  std::vector<Row> rows;
  ASSERT_EQ(ev.size(), 1u) << fly_out_;
  EXPECT_EQ(ev[0].exit_code, 128 + SIGKILL);
  EXPECT_TRUE(std::isfinite(ev[0].back)) << "the mapper did not come back";
  EXPECT_GE(json_number(js, "map_gap_max_s"), 1.0) << "no gap in tn/map: was the mapper dead?";
  rows.push_back({tn_str("SIGKILL tn-mapper at ", ev[0].t, " s, ", ev[0].speed, " m/s; restart 3 s wall later"),
                  tn_str("no map for ", json_number(js, "map_gap_max_s"), " s sim, ", ev[0].plans_while_down,
                         " plans meanwhile, all inside seen space; mapper back at ", ev[0].back, " s")});
  EXPECT_EQ(json_number(js, "reached"), 1) << fly_out_;
  rows.push_back({"(result)", flight_row(js)});
  rows.push_back(common_checks(js));
  print_table("Mapper SIGKILLed and restarted mid-flight", rows);
}

// The mapper's main loop stalled for 2 s (SIGUSR2 debug hook, TN_DEBUG_STALL_S=2).
TEST_F(Faults, MapperStalledTwoSeconds) {
  write_file(dir_ / "mission.yaml", mission_text(8.0, 0.0, 0.0));
  ::setenv("TN_DEBUG_STALL_S", "2", 1);
  const std::string js = fly({"--fault", "stall:tn-mapper@1.5"}, 60, 150);
  ::unsetenv("TN_DEBUG_STALL_S");
  const auto ev = events_of(js);
  std::vector<Row> rows;
  ASSERT_EQ(ev.size(), 1u) << fly_out_;
  EXPECT_NE(slurp(dir_ / "fly/tn-mapper.log").find("stalling the main loop for 2 s"), std::string::npos);
  EXPECT_GE(json_number(js, "map_gap_max_s"), 0.7) << "tn/map kept coming: was the mapper stalled?";
  rows.push_back({tn_str("SIGUSR2 tn-mapper at ", ev[0].t, " s (main loop blocked 2 s wall)"),
                  tn_str("no map for ", json_number(js, "map_gap_max_s"), " s sim; mapper heartbeat again at ",
                         ev[0].back, " s; no plan into unseen space")});
  EXPECT_EQ(json_number(js, "reached"), 1) << fly_out_;
  rows.push_back({"(result)", flight_row(js)});
  rows.push_back(common_checks(js));
  print_table("Mapper stalled for 2 s", rows);
}

// Bad input on the bus mid-flight (fault_inject): NaN / jumping / old-stamped odometry, truncated
// and oversized clouds, a truncated map, an oversized mission, odometry and IMU flooded at 10x.
TEST_F(Faults, BadInputIsDroppedAndCounted) {
  write_file(dir_ / "mission.yaml", mission_text(8.0, 0.0, 0.0));
  std::unique_ptr<ChildProcess> inj;
  const std::string js = fly({}, 60, 150, [&](double sim) {
    if (sim < 1.0) return true;
    if (!inj)
      inj = std::make_unique<ChildProcess>(std::vector<std::string>{TN_FAULT_INJECT, "--each-s", "0.8"},
                                           (dir_ / "inject.out").string(), (dir_ / "inject.err").string());
    return inj->running();  // until it is done (its DDS participant gone before the final check)
  });
  ASSERT_TRUE(inj) << "the flight ended before the injection: " << fly_out_;
  const auto code = inj->wait(30);
  EXPECT_EQ(code.value_or(-1), 0) << inj->err();
  const std::string injected = inj->out();
  const std::string tracker = heartbeat_of(js, "tn-tracker"), planner = heartbeat_of(js, "tn-planner"),
                    mapper = heartbeat_of(js, "tn-mapper");
  std::vector<Row> rows;
  const std::regex re("INJECTED \\{\"kind\": \"([a-z-]+)\", \"samples\": ([0-9]+)\\}");
  int kinds = 0;
  for (auto it = std::sregex_iterator(injected.begin(), injected.end(), re); it != std::sregex_iterator(); ++it) {
    ++kinds;
    EXPECT_GT(std::stoi((*it)[2]), 0) << (*it)[1] << " sent nothing";
    rows.push_back({tn_str((*it)[1].str(), ": ", (*it)[2].str(), " samples"), ""});
  }
  EXPECT_EQ(kinds, 9) << injected;
  // Dropped and counted by each reader.
  const double tr_odom = detail_number(tracker, "odom_invalid");
  const std::string tr_sum = summary_line(dir_ / "fly/tn-tracker.log", "TRACKER");
  EXPECT_GT(tr_odom, 0) << tracker;
  EXPECT_EQ(detail_number(tracker, "traj_invalid"), 0) << tracker;
  EXPECT_GT(detail_number(planner, "odom_invalid"), 0) << planner;
  EXPECT_GE(detail_number(planner, "map_invalid"), 1) << planner;
  EXPECT_GE(detail_number(planner, "mission_invalid"), 1) << planner;
  std::smatch mm;
  ASSERT_TRUE(std::regex_search(mapper, mm, std::regex("invalid pts/odom/imu ([0-9]+)/([0-9]+)/([0-9]+)"))) << mapper;
  EXPECT_GT(std::stod(mm[1]), 0) << mapper;  // truncated + oversized clouds
  EXPECT_GT(std::stod(mm[2]), 0) << mapper;  // NaN / jumping / old odometry
  rows.push_back({"(dropped and counted)",
                  tn_str("tracker odom_invalid ", tr_odom, ", traj_invalid ", detail_number(tracker, "traj_invalid"),
                         "; planner odom/map/mission invalid ", detail_number(planner, "odom_invalid"), "/",
                         detail_number(planner, "map_invalid"), "/", detail_number(planner, "mission_invalid"),
                         "; mapper invalid clouds/odom/imu ", mm[1].str(), "/", mm[2].str(), "/", mm[3].str())});
  EXPECT_EQ(json_number(js, "reached"), 1) << fly_out_;
  rows.push_back(
      {"(result)", tn_str(flight_row(js), "; tracker loop p99 ", json_number(tr_sum, "loop_p99_us"), " us")});
  rows.push_back(common_checks(js));
  print_table("Bad input mid-flight (fault_inject)", rows);
}

}  // namespace
}  // namespace tn::itest

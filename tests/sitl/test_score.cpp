// Scoring a flight on hand-made observations: references, tracking in the gaps, planning
// statistics with a failure row, progress reversals, recoveries, the time and length ratios.
#include <gtest/gtest.h>

#include <cmath>

#include "tn/sitl/score.hpp"
#include "tn/transport/msgs.hpp"

namespace {

using namespace tn::sitl;

/// A straight-line plan from `p0` at `v` [m/s] for `duration_s`.
Plan line_plan(std::uint64_t id, double recv_s, double start_s, Eigen::Vector3d p0, Eigen::Vector3d v,
               double duration_s) {
  tn::traj::Piece piece;
  piece.duration = duration_s;
  piece.coeffs.col(0) = p0;
  piece.coeffs.col(1) = v;
  return {id, tn::s_to_ns(recv_s), tn::s_to_ns(start_s), tn::traj::Trajectory({piece})};
}

TruthSample at(double t_s, double x, double y = 0) {
  TruthSample s;
  s.t = tn::s_to_ns(t_s);
  s.p = Eigen::Vector3d(x, y, 1.0);
  return s;
}

StatusRow row(int state, double t_s, double total_s, std::string recovery = "") {
  StatusRow r;
  r.state = state;
  r.stamp = tn::s_to_ns(t_s);
  r.total = total_s;
  r.lqmt = total_s / 10;
  r.recovery = std::move(recovery);
  return r;
}

constexpr int kOk = tn_msgs::PLANNER_STATE_SUCCEEDED;
constexpr int kFailed = tn_msgs::PLANNER_STATE_FAILED;

TEST(Score, MedianOfOddEvenAndEmpty) {
  EXPECT_DOUBLE_EQ(median({3, 1, 2}), 2.0);
  EXPECT_DOUBLE_EQ(median({4, 1, 3, 2}), 2.5);
  EXPECT_TRUE(std::isnan(median({})));
}

TEST(Score, ReferenceIsTheNewestStartedPlanHeldAtItsEnd) {
  const std::vector<Plan> plans = {line_plan(1, 0.0, 1.0, {0, 0, 1}, {1, 0, 0}, 2.0),
                                   line_plan(2, 2.0, 2.5, {5, 0, 1}, {0, 1, 0}, 1.0)};
  EXPECT_FALSE(reference_at(plans, tn::s_to_ns(0.5)));  // nothing started yet
  EXPECT_NEAR(reference_at(plans, tn::s_to_ns(1.5))->x(), 0.5, 1e-12);
  EXPECT_NEAR(reference_at(plans, tn::s_to_ns(2.2))->x(), 1.2, 1e-12);  // plan 2 received, not started
  EXPECT_NEAR(reference_at(plans, tn::s_to_ns(3.0))->y(), 0.5, 1e-12);  // plan 2 now
  EXPECT_NEAR(reference_at(plans, tn::s_to_ns(9.0))->y(), 1.0, 1e-12);  // held at its end
}

TEST(Score, TrackingErrorInsideTheGapBandOnly) {
  Observation obs;
  obs.plans = {line_plan(1, 0.0, 0.0, {0, 0, 1}, {1, 0, 0}, 10.0)};
  // 0.1 m off the reference at x = 1, 0.3 m off at x = 4 (inside the gap band around x = 4).
  obs.truth = {at(1.0, 1.0, 0.1), at(4.0, 4.0, 0.3)};
  tn::map::Gap gap;
  gap.center = Eigen::Vector3d(4.2, 0, 1);
  gap.normal = Eigen::Vector3d::UnitX();
  const auto samples = track(obs, {gap}, 0.5);
  ASSERT_EQ(samples.size(), 2u);
  EXPECT_FALSE(samples[0].in_gap);
  EXPECT_TRUE(samples[1].in_gap);
  const TrackingScore t = score_tracking(samples);
  EXPECT_EQ(t.gap_samples, 1u);
  EXPECT_NEAR(t.gap_rms_m, 0.3, 1e-9);
  EXPECT_NEAR(t.gap_max_m, 0.3, 1e-9);
  EXPECT_NEAR(t.rms_m, std::sqrt((0.01 + 0.09) / 2), 1e-9);
}

TEST(Score, FailureRowCountsAsAttemptNotAsPlanTime) {
  std::vector<StatusRow> status = {row(kOk, 1, 0.010), row(kFailed, 2, 0.030), row(kOk, 3, 0.020),
                                   row(tn_msgs::PLANNER_STATE_GOAL_REACHED, 4, 0.5)};
  const PlanningScore p = score_planning(status);
  EXPECT_EQ(p.failures, 1u);
  EXPECT_NEAR(p.median_ms, 15.0, 1e-9);          // the two successes
  EXPECT_NEAR(p.attempt_median_ms, 20.0, 1e-9);  // successes and the failure, not the goal row
  EXPECT_NEAR(p.attempt_success_rate, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(p.stages.lqmt, 1.5, 1e-9);
  EXPECT_DOUBLE_EQ(p.stages.se3, 0.0);  // zero times are times, not missing
  EXPECT_EQ(p.recoveries, 0);
}

TEST(Score, RecoveryLastsUntilThePlainSuccessAfterIt) {
  std::vector<StatusRow> status = {row(kOk, 1, 0.01), row(kFailed, 2, 0.01, "backup"), row(kOk, 3, 0.01, "backup"),
                                   row(kOk, 4, 0.01), row(kFailed, 6, 0.01, "hover")};
  const auto iv = recovery_intervals(status);
  ASSERT_EQ(iv.size(), 2u);
  EXPECT_EQ(iv[0].first, tn::s_to_ns(2));
  EXPECT_EQ(iv[0].second, tn::s_to_ns(4));
  EXPECT_EQ(iv[1].first, tn::s_to_ns(6));
  EXPECT_EQ(iv[1].second, std::numeric_limits<tn::TimeNs>::max());  // still recovering
  EXPECT_EQ(score_planning(status).recoveries, 2);
}

/// Along x towards a goal at x = 6, with a step back of `back_m` at t = 3 s.
std::vector<TruthSample> out_and_back(double back_m) {
  std::vector<TruthSample> truth;
  double x = 0;
  for (int i = 0; i <= 6; ++i) truth.push_back(at(i, x += 0.5));
  for (int i = 1; i <= 4; ++i) truth.push_back(at(6 + 0.25 * i, x -= back_m / 4));
  for (int i = 1; i <= 8; ++i) truth.push_back(at(7 + i, x += 0.5));
  return truth;
}

TEST(Score, ProgressReversalOverHalfAMetreCountsOnce) {
  tn::planner::Mission mission;
  mission.waypoints = {Eigen::Vector3d(8, 0, 1)};
  const auto far = score_progress(out_and_back(0.7), &mission, {}, 0, tn::s_to_ns(100));
  EXPECT_EQ(far.reversals, 1);
  EXPECT_NEAR(far.flown_length_m, 14 * 0.5 + 0.7, 1e-9);
  EXPECT_EQ(score_progress(out_and_back(0.3), &mission, {}, 0, tn::s_to_ns(100)).reversals, 0);
  // The same step back inside a logged recovery does not count.
  const std::vector<StatusRow> recovering = {row(kFailed, 5.5, 0.01, "backup"), row(kOk, 8, 0.01)};
  EXPECT_EQ(score_progress(out_and_back(0.7), &mission, recovering, 0, tn::s_to_ns(100)).reversals, 0);
  // Outside [t0, t_end] nothing counts, not even the length.
  const auto window = score_progress(out_and_back(0.7), &mission, {}, tn::s_to_ns(8), tn::s_to_ns(100));
  EXPECT_EQ(window.reversals, 0);
  EXPECT_NEAR(window.flown_length_m, 7 * 0.5, 1e-9);
}

TEST(Score, TimeAndLengthRatiosAgainstTheOfflinePlan) {
  Observation obs;
  obs.plans = {line_plan(2, 2.5, 3.0, {1, 0, 1}, {1, 0, 0}, 9.0), line_plan(1, 1.5, 2.0, {0, 0, 1}, {1, 0, 0}, 9.0)};
  obs.truth = {at(2.0, 0.0), at(7.0, 3.0), at(12.0, 6.0)};
  obs.goal_reached = true;
  obs.goal_ns = tn::s_to_ns(12.0);
  obs.now = tn::s_to_ns(12.5);
  ScoreInputs in;
  in.offline.duration_s = 4.0;
  in.offline.length_m = 5.0;
  in.contacts = 0;
  const FlightScore f = score_flight(obs, track(obs, {}, 0.5), in);
  EXPECT_TRUE(f.reached);
  EXPECT_EQ(f.t0, tn::s_to_ns(2.0));  // the first plan's start (lowest id), not the first in the list
  EXPECT_NEAR(f.flight_s, 10.0, 1e-9);
  EXPECT_NEAR(f.time_ratio, 10.0 / 4.0, 1e-9);
  EXPECT_NEAR(f.progress.flown_length_m, 6.0, 1e-9);
  EXPECT_NEAR(f.length_ratio, 6.0 / 5.0, 1e-9);
  EXPECT_NEAR(f.first_plan_s, 1.5, 1e-9);
  EXPECT_EQ(f.replans, 2u);
  EXPECT_NEAR(f.final_position.x(), 6.0, 1e-12);
  // Not reached: no ratios, and the flight ends at the last clock sample.
  obs.goal_reached = false;
  const FlightScore g = score_flight(obs, track(obs, {}, 0.5), in);
  EXPECT_TRUE(std::isnan(g.time_ratio));
  EXPECT_TRUE(std::isnan(g.length_ratio));
  EXPECT_NEAR(g.flight_s, 10.5, 1e-9);
}

TEST(Score, ContactsFromTheLastDriverSummaryLine) {
  EXPECT_EQ(contacts_from_driver_log("starting\nno summary\n"), -1);
  EXPECT_EQ(contacts_from_driver_log("DRIVER {\"published\": 3, \"contacts\": 2}\n"
                                     "=== tn fly: restarting tn-driver (start 2) ===\n"
                                     "DRIVER {\"published\": 9, \"contacts\": 0}\n"),
            0);
  EXPECT_EQ(contacts_from_driver_log("x DRIVER {\"contacts\": 7}"), 7);
}

}  // namespace

// The observer's bookkeeping on plain data: plan samples against the maps (occupied, in unseen
// space, outside every map) and the seen grid that remembers space an earlier map saw.
#include <gtest/gtest.h>

#include "tn/sitl/observation.hpp"

namespace {

using namespace tn::sitl;

void set_bit(std::vector<std::uint64_t>& bits, std::size_t l) { bits[l >> 6] |= std::uint64_t{1} << (l & 63); }

/// A 4 x 2 x 2 window of 0.5 m cells at the origin; with `known`: cells x = 0, 1 known, (1, 0, 0) occupied.
std::shared_ptr<const tn::map::OccupancySnapshot> window(bool known) {
  auto s = std::make_shared<tn::map::OccupancySnapshot>();
  s->resolution_m = 0.5;
  s->dims = Eigen::Vector3i(4, 2, 2);
  s->occupied.assign(1, 0);
  s->known.assign(1, 0);
  if (known) {
    for (int z = 0; z < 2; ++z)
      for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 2; ++x) set_bit(s->known, (z * 2 + y) * 4 + x);
    set_bit(s->occupied, 1);
  }
  return s;
}

/// A plan along x at y = z = 0.25 from x0, 1 m/s for `duration_s`: samples every 0.05 s.
tn::traj::Trajectory along_x(double x0, double duration_s) {
  tn::traj::Piece p;
  p.duration = duration_s;
  p.coeffs.col(0) = Eigen::Vector3d(x0, 0.25, 0.25);
  p.coeffs.col(1) = Eigen::Vector3d(1, 0, 0);
  return tn::traj::Trajectory({p});
}

tn::map::Aabb world_box() {
  tn::map::Aabb b;
  b.min = Eigen::Vector3d(-1, -1, -1);
  b.max = Eigen::Vector3d(5, 2, 2);
  return b;
}

TEST(Observation, PlanSamplesAgainstTheMaps) {
  Observation obs;
  obs.on_plan(1, 0, along_x(0.27, 3.0));  // no map yet: nothing counted, the plan kept
  EXPECT_EQ(obs.plan_samples, 0u);
  ASSERT_EQ(obs.plans.size(), 1u);
  obs.on_map(window(true), world_box());
  obs.on_plan(2, 0, along_x(0.27, 3.0));  // x = 0.27 + 0.05 k, k = 0..60, and the end (s = 2.99999... is one)
  EXPECT_EQ(obs.plan_samples, 62u);
  EXPECT_EQ(obs.plan_samples_occupied, 10u);  // k = 5..14 in cell (1, 0, 0)
  EXPECT_EQ(obs.plan_samples_unseen, 47u);    // from k = 15 on: unknown in the window or beyond it
  EXPECT_EQ(obs.plan_samples_outside, 0u);    // the seen grid covers the world's box
  EXPECT_EQ(obs.plans_unseen, 1u);
  obs.on_plan(3, 0, along_x(10.0, 1.0));  // beyond the world's box and every map
  EXPECT_EQ(obs.plan_samples_outside, 21u);
  EXPECT_EQ(obs.plans_unseen, 1u);
}

TEST(Observation, SpaceSeenByAnEarlierMapStaysSeen) {
  Observation obs;
  obs.on_map(window(true), world_box());
  for (int i = 0; i < 5; ++i) obs.on_map(window(false), world_box());  // a restarted mapper: empty maps
  ASSERT_EQ(obs.maps.size(), 5u);                                      // the known one is gone
  obs.on_plan(1, 0, along_x(0.27, 0.7));                               // x in [0.27, 0.97]: seen before
  EXPECT_EQ(obs.plan_samples, 15u);
  EXPECT_EQ(obs.plan_samples_unseen, 0u);
  EXPECT_EQ(obs.plan_samples_occupied, 0u);  // only the newest map's occupied cells count
  EXPECT_EQ(obs.maps_received, 6u);
}

TEST(Observation, MapGapAndGoalAndHeartbeats) {
  Observation obs;
  obs.on_clock(tn::s_to_ns(1.0), 0.0);
  EXPECT_FALSE(obs.running);
  EXPECT_FALSE(obs.on_truth({}));  // before the clock runs: not kept
  obs.on_clock(tn::s_to_ns(1.1), 0.5);
  EXPECT_TRUE(obs.running);
  obs.on_map(window(false), {});
  obs.on_clock(tn::s_to_ns(1.6), 0.5);
  obs.on_map(window(false), {});
  obs.on_clock(tn::s_to_ns(1.7), 0.5);
  obs.on_map(window(false), {});
  EXPECT_EQ(obs.map_gap_max_ns, tn::s_to_ns(0.5));
  EXPECT_TRUE(obs.seen.empty());  // no world box
  StatusRow r;
  r.stamp = tn::s_to_ns(2.0);
  obs.on_status(r, true);
  obs.on_status(r, true);
  EXPECT_TRUE(obs.goal_reached);
  EXPECT_EQ(obs.goal_ns, tn::s_to_ns(2.0));
  EXPECT_EQ(obs.status.size(), 2u);
  obs.on_heartbeat("tn-mapper", 1, false, "maps 3");
  obs.on_heartbeat("tn-mapper", 2, true, "stopping");
  EXPECT_EQ(obs.hb_detail["tn-mapper"], "maps 3");  // the last detail before stopping
  EXPECT_EQ(obs.hb_count["tn-mapper"], 2u);
  EXPECT_EQ(obs.hb_state["tn-mapper"], 2);
}

}  // namespace

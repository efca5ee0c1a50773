// After warm-up, PlanningMapBuilder::update and the copy of its map into a recycled DualMap (what
// tn-planner's map thread does per tn/map) do not allocate: global operator new is counted here.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "../common/count_allocations.hpp"
#include "flight_maps.hpp"
#include "tn/map/planning_map.hpp"

namespace tn::map {
namespace {

TEST(PlanningMapAlloc, SteadyStateIngestDoesNotAllocate) {
  maptest::FlightOptions fo;
  fo.world = "maze";
  fo.points_per_scan = 6000;
  fo.speed_mps = 3.0;
  fo.window_size_m = Eigen::Vector3d(7.9, 6.1, 2.3);
  fo.recenter_distance_m = 0.25;
  auto f = maptest::Flight::create(fo);
  ASSERT_TRUE(f.ok()) << f.status().to_string();
  std::vector<OccupancySnapshot> snaps;
  std::size_t slides = 0;
  for (int k = 0; k < 12; ++k) {
    ASSERT_TRUE(f->step().ok());
    snaps.push_back(f->map().snapshot());
    if (k > 0) slides += snaps[k].origin_cell != snaps[k - 1].origin_cell;
  }
  ASSERT_GE(slides, 2u);
  auto b = PlanningMapBuilder::create({});
  ASSERT_TRUE(b.ok());
  DualMap handed;
  // The same sequence of consecutive snapshots (forth and back) three times; the first two size
  // every buffer, the third is counted.
  long allocs = 0;
  std::size_t incremental = 0;
  for (int pass = 0; pass < 3; ++pass) {
    if (pass == 2) {
      tn::test::allocations = 0;
      tn::test::counting = true;
    }
    for (std::size_t i = 0; i < 2 * snaps.size() - 2; ++i) {
      const std::size_t k = i < snaps.size() ? i : 2 * snaps.size() - 2 - i;
      const bool ok = b->update(snaps[k]).ok();
      handed = b->map();
      if (pass == 2) incremental += !b->last_update().full;
      if (!ok) {
        tn::test::counting = false;
        FAIL() << "update " << k << " failed";
      }
    }
    if (pass == 2) {
      tn::test::counting = false;
      allocs = tn::test::allocations.load();
    }
  }
  EXPECT_EQ(incremental, 2 * snaps.size() - 2);
  EXPECT_EQ(allocs, 0) << "allocations in " << 2 * snaps.size() - 2 << " steady-state updates";
  EXPECT_GT(handed.points.points().size(), 1000u);
}

}  // namespace
}  // namespace tn::map

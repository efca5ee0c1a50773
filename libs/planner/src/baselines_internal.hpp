#pragma once
// Helpers the comparison methods share (baselines.cpp), for their own files (baseline_*.cpp).
#include <string>
#include <vector>

#include "pipeline.hpp"

namespace tn::planner::internal {

/// Verifies `out` with the plan's verifier (the same as MR-search's): ctx.result is then a success
/// with `out`, or a failure naming the verifier's summary (`out` kept as rejected).
void finish(Context& ctx, const traj::Trajectory& out);
/// ctx.result becomes a failure with reason `why`.
void fail(Context& ctx, const std::string& why);
/// One A* from a to b on `grid` over the whole route (a window growing ×3 from the configured
/// margin up to the whole map); the path's ends are a and b.
Expected<std::vector<Vector3d>> whole_route_search(Context& ctx, const map::VoxelGrid& grid, const Vector3d& a,
                                                   const Vector3d& b);
/// True if the straight segment a→b crosses no occupied cell of `grid` (Amanatides–Woo traversal).
bool grid_visible(const map::VoxelGrid& grid, const Vector3d& a, const Vector3d& b);

/// Han et al.'s planner as their code runs it (baseline_han.cpp).
void plan_han(Context& ctx, const traj::State& start, const traj::State& goal);
/// Liu et al.'s search-based SE(3) planner (baseline_liu.cpp).
void plan_liu(Context& ctx, const traj::State& start, const traj::State& goal);

}  // namespace tn::planner::internal

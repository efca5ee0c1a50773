// Stages 1 and 2 of the MR-search pipeline: the global LQMT guide and its colliding segments, and
// the multi-resolution search race on one segment.
#include <algorithm>

#include "pipeline.hpp"
#include "tn/core/log.hpp"

namespace tn::planner::internal {

Expected<Decomposition> decompose(Context& ctx, const traj::State& start_in, const traj::State& goal) {
  StageTimer t(ctx.result.timing_s, "lqmt");
  const VehicleConfig& v = ctx.vehicle;
  traj::KinematicLimits lim{v.v_max_mps, v.a_max_mps2, v.j_max_mps3};
  traj::LqmtFeasibleOptions lo;
  lo.lqmt = ctx.opts.lqmt;
  // The guide starts with the start's derivatives up to guide_start_order only (a replan's start
  // jerk — tens of m/s^3 where the committed plan brakes — swings the one-piece guide metres off the
  // way, and its colliding segments with it); the sub-problems start at the full state.
  const traj::State start = [&] {
    traj::State s = start_in;
    if (ctx.opts.guide_start_order < 3) s.j.setZero();
    if (ctx.opts.guide_start_order < 2) s.a.setZero();
    return s;
  }();
  auto piece = traj::lqmt_feasible(start, goal, lim, lo);
  if (!piece && piece.status().code() == ErrorCode::kFailed) {
    // No duration keeps one polynomial within every limit (e.g. a replan from a state with high
    // acceleration and jerk: short pieces break a_max / j_max, long ones overshoot v_max). The
    // global trajectory only guides the decomposition; the optimisers and the verifier enforce the
    // limits: take the unconstrained LQMT piece.
    piece = traj::lqmt(start, goal, ctx.opts.lqmt);
  }
  if (!piece) return piece.status().with_context("global LQMT trajectory");
  Decomposition d;
  d.global.append(*piece);
  SegmentOptions so;
  so.step_m = 0.5 * ctx.maps.hrm.resolution();
  so.pad_m = ctx.opts.segment_pad_m;
  d.segments = colliding_segments(d.global, ctx.maps.lrm, so, &ctx.maps.hrm);
  return d;
}

Expected<search::MrDecision> search_segment(Context& ctx, search::MrSearch& mr, const Segment& seg) {
  StageTimer t(ctx.result.timing_s, "search");
  // A search that exhausts its window may only lack room for the detour: grow the window until a
  // search finishes, a budget runs out, or the window is the whole map.
  search::SearchOptions so = ctx.opts.search;
  const double map_extent = ctx.maps.bounds.size().maxCoeff();
  for (int attempt = 0;; ++attempt) {
    if (ctx.expired()) return ctx.deadline_error("search");
    so.wall_cap_s = std::min(ctx.opts.search.wall_cap_s, std::max(1e-3, ctx.remaining_s()));
    TN_RETURN_IF_ERROR(mr.set_options(so).with_context("search options"));
    auto dec = mr.search(ctx.maps.hrm, ctx.maps.lrm, seg.s, seg.e);
    if (dec)
      log::debug("search (", seg.s.transpose(), ") -> (", seg.e.transpose(), ") margin ", so.window_margin_m, ": ",
                 search::to_string(dec->winner), " in ", 1e3 * dec->total_time_s, " ms; LRS ",
                 search::to_string(dec->lrs.outcome), " ", dec->lrs.expanded, " exp ", 1e3 * dec->lrs.time_s,
                 " ms; HRS ", search::to_string(dec->hrs.outcome), " ", dec->hrs.expanded, " exp ",
                 1e3 * dec->hrs.time_s, " ms");
    if (!dec || dec->winner != search::Winner::kNone) return dec;
    const bool window_bound =
        dec->lrs.reason == search::FailReason::kExhausted || dec->hrs.reason == search::FailReason::kExhausted;
    if (!window_bound) return dec;
    if (so.window_margin_m >= map_extent || attempt >= ctx.opts.search_window_retries) {
      if (!ctx.opts.search_raw_fallback || dec->hrs.reason != search::FailReason::kExhausted) return dec;
      // The inflated HRM is closed everywhere in the window: once more on the raw HRM.
      auto raw = mr.search(ctx.maps.hrm_raw, ctx.maps.lrm, seg.s, seg.e);
      if (raw && raw->winner != search::Winner::kNone) {
        log::debug("search (", seg.s.transpose(), ") -> (", seg.e.transpose(), "): found on the raw HRM only");
        return raw;
      }
      return dec;
    }
    so.window_margin_m = std::min(ctx.opts.search_window_growth * so.window_margin_m, map_extent);
  }
}

}  // namespace tn::planner::internal

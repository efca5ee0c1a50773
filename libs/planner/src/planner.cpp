// Planner::plan: the MR-search pipeline (planner.hpp) — decompose → search → blocks → chunks →
// refine → verify, each stage in its own file (stage_*.cpp), data moving one way.
#include "tn/planner/planner.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "pipeline.hpp"
#include "tn/core/clock.hpp"
#include "tn/core/log.hpp"

namespace tn::planner {

using Eigen::Vector3d;
using internal::Context;
using internal::CorridorChain;
using internal::R3Chunk;
using internal::Se3Block;
using internal::Segment;
using internal::StageTimer;

const char* to_string(Method m) {
  switch (m) {
    case Method::kMr:
      return "mr";
    case Method::kHan:
      return "han";
    case Method::kR3:
      return "r3";
    case Method::kLiu:
      return "liu";
  }
  return "?";
}

Expected<Method> parse_method(const std::string& text) {
  if (text == "mr") return Method::kMr;
  if (text == "han") return Method::kHan;
  if (text == "r3") return Method::kR3;
  if (text == "liu") return Method::kLiu;
  return InvalidArgument("method '", text, "' is not one of mr, han, r3, liu");
}

struct Planner::Impl {
  explicit Impl(const PlannerOptions& o) : mr(o.search) {}
  search::MrSearch mr;  // segment 0 (and the baselines)
  // One MR-search per further segment: an HRS-won segment keeps its suspended LRS until its SE(3)
  // sub-problem is decided, while the next segments are searched. Kept between plans.
  std::vector<std::unique_ptr<search::MrSearch>> more;
  search::MrSearch& for_segment(std::size_t i, const search::SearchOptions& o) {
    if (i == 0) return mr;
    while (more.size() < i) more.push_back(std::make_unique<search::MrSearch>(o));
    return *more[i - 1];
  }
};

Planner::Planner(const VehicleConfig& vehicle, const PlannerOptions& options)
    : vehicle_(vehicle), options_(options), impl_(std::make_unique<Impl>(options)) {}
Planner::~Planner() = default;

namespace {

/// One colliding segment on its way through stages 2 and 3.
struct SegmentWork {
  SegmentReport rep;
  search::MrSearch* mr = nullptr;
  search::MrDecision dec;
  std::vector<Vector3d> qd;  // HRS path, densified
  double run_before = 0, run_after = 0;
  Expected<Se3Block> block = Status(ErrorCode::kInternal, "not solved");
  PlanResult scratch;  // the task's own timing and diagnostics (merged afterwards)
};

/// The blocks of `traj` from the pieces each chain holds in it.
std::vector<BlockReport> block_reports(const traj::Trajectory& traj, const std::vector<const CorridorChain*>& chains,
                                       const std::vector<const Se3Block*>& chain_block,
                                       const std::vector<int>& pieces_per_chain) {
  std::vector<BlockReport> out;
  std::size_t piece = 0;
  double t = 0.0;
  for (std::size_t c = 0; c < chains.size(); ++c) {
    const double t0 = t;
    for (int k = 0; k < pieces_per_chain[c] && piece < traj.size(); ++k) t += traj.pieces()[piece++].duration;
    if (chain_block[c] == nullptr) continue;
    BlockReport b;
    b.t_begin = t0;
    b.t_end = t;
    for (const auto& s : chain_block[c]->seeds) {
      b.seed_directions.push_back(s.direction);
      b.seed_midpoints.push_back(s.midpoint);
    }
    out.push_back(std::move(b));
  }
  return out;
}

}  // namespace

PlanResult Planner::plan(const map::DualMap& maps, const traj::State& start, const traj::State& goal) {
  Stopwatch total;
  PlanResult result;
  for (const char* k : {"lqmt", "search", "line_seed", "corridor", "shortcut", "se3", "r3", "refine", "verify"})
    result.timing_s[k] = 0.0;
  Context ctx{maps, vehicle_, options_, result};
  // Corridor planes are pushed back from every obstacle point by the verifier's margin plus the
  // corridor margin (SE(3): the ellipsoid must stay inside), and by r more for R3 (the sphere).
  // The optimisers accept a result that crosses a face by up to their corridor tolerance: keep that
  // much more, so that an accepted result always passes the verifier's margin.
  ctx.point_margin = options_.verify.safety_margin_m + options_.corridor_margin_m +
                     std::max({options_.optim_se3.corridor_tolerance_m, options_.optim_r3.corridor_tolerance_m,
                               options_.optim_refine.corridor_tolerance_m});
  ctx.body_clearance = vehicle_.radius_m + options_.verify.safety_margin_m;
  ctx.end_clearance = vehicle_.radius_m + ctx.point_margin +
                      std::max(options_.optim_se3.corridor_margin_m, options_.optim_r3.corridor_margin_m) + 0.02;
  ctx.deadline_ns = SteadyClock().now() + s_to_ns(options_.timeout_s);
  if (options_.method != Method::kMr) {
    internal::plan_baseline(options_.method, ctx, impl_->mr, start, goal);
    result.status = result.ok ? Status::Ok() : Status(ErrorCode::kFailed, result.reason);
    result.planning_time_s = total.elapsed_s();
    return result;
  }
  auto fail = [&](const char* stage, const Status& why) {
    result.ok = false;
    result.status = why.ok() ? Status(ErrorCode::kInternal, "failed without a reason") : why;
    result.reason = result.status.message();
    result.failed_stage = stage;
    if (result.rejected.empty()) result.rejected = std::move(result.traj);
    result.traj = traj::Trajectory();
    result.planning_time_s = total.elapsed_s();
    return result;
  };

  // 1. decompose
  auto dec = internal::decompose(ctx, start, goal);
  if (!dec) return fail("decompose", dec.status());
  const std::vector<Segment>& segments = dec->segments;

  // 2. search, and 3. blocks: the SE(3) sub-problems of HRS-won segments are independent of each
  // other; worker threads solve them while the next segments are searched, then the calling thread
  // helps (at most se3_threads threads). Each result depends only on its own segment, so the plan
  // does not depend on the thread count or timing.
  std::vector<SegmentWork> work(segments.size());
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int nthreads = options_.se3_threads > 0 ? options_.se3_threads : hw;
  Stopwatch se3_wall;
  {
    internal::TaskPool pool(nthreads - 1);
    for (std::size_t si = 0; si < segments.size(); ++si) {
      const Segment& seg = segments[si];
      SegmentWork& w = work[si];
      w.rep.s = seg.s;
      w.rep.e = seg.e;
      w.mr = &impl_->for_segment(si, options_.search);
      auto d = internal::search_segment(ctx, *w.mr, seg);
      if (!d) {
        pool.finish();
        return fail("search", d.status().with_context(str("segment ", si)));
      }
      if (d->winner == search::Winner::kNone) {
        pool.finish();
        w.rep.decision = "failed";
        w.rep.note = d->reason;
        for (std::size_t k = 0; k <= si; ++k) result.segments.push_back(work[k].rep);
        return fail("search", Error(ErrorCode::kFailed, "segment ", si, " (", seg.s.transpose(), ") -> (",
                                    seg.e.transpose(), "): no path: ", d->reason));
      }
      w.dec = std::move(*d);
      if (w.dec.winner != search::Winner::kHRS) continue;
      // The HRS path resampled at a quarter HRM cell, so that a thin wall's hole holds several
      // waypoints (the line seed needs at least two narrow ones).
      w.qd = internal::densify(w.dec.path, 0.25 * maps.hrm.resolution());
      // Room for the neighbouring R3 pieces to reach / shed the block's speed: the global
      // trajectory's free stretch before and after this segment.
      const double from = si == 0 ? 0.0 : segments[si - 1].t_end;
      w.run_before = si == 0 && seg.from_start ? 0.0 : internal::path_length(dec->global, from, seg.t_begin);
      const double to = si + 1 < segments.size() ? segments[si + 1].t_begin : dec->global.duration();
      w.run_after = seg.to_goal ? 0.0 : internal::path_length(dec->global, seg.t_end, to);
      pool.push([&, si] {
        SegmentWork& ws = work[si];
        for (const char* key : {"line_seed", "corridor", "se3", "verify"}) ws.scratch.timing_s[key] = 0.0;
        Context wctx = ctx.with(options_, ws.scratch);
        wctx.fixed_head = segments[si].from_start ? &start : nullptr;
        wctx.fixed_tail = segments[si].to_goal ? &goal : nullptr;
        ws.block = internal::solve_se3_with_retries(wctx, ws.qd, ws.run_before, ws.run_after);
      });
    }
    pool.finish();
  }
  result.se3_wall_s = se3_wall.elapsed_s();
  for (SegmentWork& w : work) {
    if (w.dec.winner != search::Winner::kHRS) continue;
    for (const auto& [key, v] : w.scratch.timing_s) result.timing_s[key] += v;
    if (!w.block && !w.scratch.rejected.empty()) result.rejected = w.scratch.rejected;
  }

  // The R3 polylines between the blocks (in flight order); a failed SE(3) sub-problem wakes its
  // segment's suspended LRS for a detour.
  std::vector<std::vector<Vector3d>> polylines(1, std::vector<Vector3d>{start.p});
  std::vector<const Se3Block*> blocks;
  const double sample_step = 0.5;
  double t_cursor = 0.0;
  for (std::size_t si = 0; si < segments.size(); ++si) {
    const Segment& seg = segments[si];
    SegmentWork& w = work[si];
    internal::append_samples(dec->global, t_cursor, seg.t_begin, sample_step, polylines.back());
    if (!seg.from_start) polylines.back().push_back(seg.s);
    if (w.dec.winner == search::Winner::kLRS) {
      w.rep.decision = "R3";
      polylines.back().insert(polylines.back().end(), w.dec.path.begin(), w.dec.path.end());
    } else if (w.block) {
      w.rep.decision = "SE3";
      const auto& q = w.qd;
      polylines.back().insert(polylines.back().end(), q.begin(), q.begin() + w.block->q_begin + 1);
      polylines.emplace_back(q.begin() + w.block->q_end, q.end());
      blocks.push_back(&*w.block);
    } else {
      w.rep.decision = "SE3->R3";
      w.rep.note = w.block.status().message();
      w.rep.hrs_path = w.dec.path;  // for the caller (the receding planner lines up before the gap)

      if (w.block.status().code() == ErrorCode::kTimeout) {
        for (std::size_t k = 0; k <= si; ++k) result.segments.push_back(work[k].rep);
        return fail("blocks", w.block.status().with_context(str("segment ", si)));
      }
      Expected<std::vector<Vector3d>> lrs = Status(ErrorCode::kInternal, "LRS not resumable");
      {
        StageTimer t(result.timing_s, "search");
        if (w.mr->lrs_resumable()) lrs = w.mr->wake_lrs();
      }
      if (!lrs) {
        for (std::size_t k = 0; k <= si; ++k) result.segments.push_back(work[k].rep);
        return fail("blocks", Error(ErrorCode::kFailed, "segment ", si, ": SE(3) failed (", w.block.status().message(),
                                    ") and the woken LRS found no detour (", lrs.status().message(), ")"));
      }
      polylines.back().insert(polylines.back().end(), lrs->begin(), lrs->end());
    }
    if (!seg.to_goal) polylines.back().push_back(seg.e);
    t_cursor = seg.t_end;
  }
  for (const SegmentWork& w : work) result.segments.push_back(w.rep);
  internal::append_samples(dec->global, t_cursor, dec->global.duration(), sample_step, polylines.back());
  polylines.back().push_back(goal.p);

  // 4. chunks: R3 sub-problems between the blocks, with the blocks' end states as boundaries;
  // independent of each other too, solved in parallel.
  struct ChunkWork {
    Expected<R3Chunk> chunk = Status(ErrorCode::kInternal, "not solved");
    PlanResult scratch;
    bool empty = false;  // no R3 piece before a block at the start / after one at the goal
  };
  std::vector<ChunkWork> chunks(polylines.size());
  {
    internal::TaskPool pool(std::min<int>(nthreads, static_cast<int>(chunks.size())) - 1);
    for (std::size_t c = 0; c < chunks.size(); ++c) {
      chunks[c].empty = (c == 0 && !blocks.empty() && blocks.front()->head_is_start) ||
                        (c == blocks.size() && !blocks.empty() && blocks.back()->tail_is_goal);
      if (chunks[c].empty) continue;
      pool.push([&, c] {
        ChunkWork& ch = chunks[c];
        const traj::State& head = c == 0 ? start : blocks[c - 1]->tail;
        const traj::State& tail = c == blocks.size() ? goal : blocks[c]->head;
        Context cctx = ctx.with(options_, ch.scratch);
        ch.chunk = internal::solve_r3(cctx, polylines[c], head, tail);
      });
    }
    pool.finish();
  }
  bool stitched_ok = true;
  std::string chunk_why;
  std::vector<const CorridorChain*> chains;  // in flight order, with the block each one is (or null)
  std::vector<const Se3Block*> chain_block;
  traj::Trajectory stitched;
  for (std::size_t c = 0; c < chunks.size(); ++c) {
    ChunkWork& ch = chunks[c];
    for (const auto& [key, v] : ch.scratch.timing_s) result.timing_s[key] += v;
    if (!ch.empty) {
      if (!ch.chunk) return fail("chunks", ch.chunk.status().with_context(str("R3 sub-problem ", c)));
      if (!ch.chunk->feasible) {
        stitched_ok = false;
        chunk_why += str(chunk_why.empty() ? "" : "; ", "R3 sub-problem ", c, ": ", ch.chunk->why);
        result.rejected = ch.chunk->traj;
      }
      chains.push_back(&ch.chunk->chain);
      chain_block.push_back(nullptr);
      stitched.append(ch.chunk->traj);
    }
    if (c < blocks.size()) {
      chains.push_back(&blocks[c]->chain);
      chain_block.push_back(blocks[c]);
      stitched.append(blocks[c]->traj);
    }
  }
  result.stitched_duration_s = stitched.duration();

  // 5. refine (the one repair stage), 6. verify: the refined trajectory if it is verified, else the
  // stitched one.
  std::optional<internal::Refined> refined;
  std::string refine_why;
  if (options_.refine) {
    auto r = internal::refine(ctx, chains, stitched, start, goal);
    if (r)
      refined = std::move(*r);
    else
      refine_why = r.status().message();
  }
  std::vector<int> pieces_per_chain;
  auto verified = [&](const traj::Trajectory& t, std::string& why) {
    StageTimer st(result.timing_s, "verify");
    const verify::VerifyReport rep = verify::verify(t, maps.points, vehicle_, options_.verify);
    if (!rep.ok) why = "verifier rejected the trajectory: " + rep.summary();
    return rep.ok;
  };
  std::string verify_why;
  if (refined && verified(refined->traj, verify_why)) {
    result.traj = std::move(refined->traj);
    result.refined = true;
    pieces_per_chain = refined->pieces_per_chain;
  } else {
    if (refined) {
      refine_why = verify_why;
      result.rejected = std::move(refined->traj);
    }
    if (!refine_why.empty()) log::debug("refined trajectory not used: ", refine_why);
    result.refine_note = refine_why;
    if (!stitched_ok) {
      return fail("refine", Error(ErrorCode::kFailed, chunk_why,
                                  options_.refine ? "; the refinement did not repair it: " + refine_why : ""));
    }
    std::string why;
    if (!verified(stitched, why)) {
      result.rejected = std::move(stitched);
      return fail("verify", Error(ErrorCode::kFailed, why));
    }
    result.traj = std::move(stitched);
    for (const CorridorChain* ch : chains) {
      int n = 0;
      for (int p : ch->pieces) n += p;
      pieces_per_chain.push_back(n);
    }
  }
  result.blocks = block_reports(result.traj, chains, chain_block, pieces_per_chain);
  for (const auto& p : result.traj.pieces()) result.se3_pieces += p.kind == traj::PieceKind::kSE3 ? 1 : 0;
  result.ok = true;
  result.status = Status::Ok();
  result.planning_time_s = total.elapsed_s();
  return result;
}

}  // namespace tn::planner

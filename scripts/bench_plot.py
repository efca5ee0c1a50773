#!/usr/bin/env python3
"""Figures of a `tn bench` result directory.

    bench_plot.py DIR

Reads DIR/summary.json (and DIR/traj_<suite>_<method>[.rejected].json, DIR/world_<suite>.pcd) and
writes:
  DIR/maze.png            computation time (median, p10-p90 band, every plan as a dot) and success
                          count against the number of gaps, per method (the paper's Maze figure);
  DIR/traj_<suite>.png    top and side view of every method's trajectory in the suite's picture
                          world (a rejected trajectory, when a method failed, is drawn dashed).
Drawing helpers (cloud reader, polynomial evaluation, body attitude) come from plot_traj.py.
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plot_traj  # noqa: E402

COLORS = {"mr": "tab:red", "han": "tab:green", "r3": "tab:blue", "liu": "tab:purple"}
LABELS = {"mr": "MR-search (proposed)", "han": "Han et al.", "r3": "R3-only", "liu": "Liu et al."}


def maze_figure(bench, out):
    runs = [r for r in bench["runs"] if r["suite"] == "maze"]
    if not runs:
        return False
    methods = bench["methods"]
    gaps = sorted({r["walls"] for r in runs})
    timeout = bench.get("timeout_s", 60.0)
    fig, (ax_t, ax_s) = plt.subplots(2, 1, figsize=(9, 7.5), sharex=True, constrained_layout=True)
    width = 0.8 / max(1, len(methods))
    for mi, m in enumerate(methods):
        c = COLORS.get(m, None)
        med, lo, hi = [], [], []
        for g in gaps:
            tc = np.array([r["planning_time_s"] for r in runs if r["method"] == m and r["walls"] == g], float)
            ok = np.array([r["ok"] for r in runs if r["method"] == m and r["walls"] == g], bool)
            # The line and band are over verified plans only; a failure is an x, never a time.
            good = tc[ok]
            med.append(np.median(good) if len(good) else np.nan)
            lo.append(np.percentile(good, 10) if len(good) else np.nan)
            hi.append(np.percentile(good, 90) if len(good) else np.nan)
            x = np.full(len(tc), g + (mi - (len(methods) - 1) / 2) * width * 0.5)
            ax_t.scatter(x[ok], 1e3 * tc[ok], s=12, color=c, alpha=0.7, marker="o", linewidths=0)
            ax_t.scatter(x[~ok], 1e3 * tc[~ok], s=16, color=c, alpha=0.7, marker="x")
            ax_s.bar(g + (mi - (len(methods) - 1) / 2) * width, ok.sum(), width, color=c,
                     label=LABELS.get(m, m) if g == gaps[0] else None)
        ax_t.plot(gaps, 1e3 * np.array(med), color=c, lw=1.8, label=LABELS.get(m, m))
        ax_t.fill_between(gaps, 1e3 * np.array(lo), 1e3 * np.array(hi), color=c, alpha=0.12)
    ax_t.axhline(1e3 * timeout, color="0.4", ls=":", lw=1)
    ax_t.set_yscale("log")
    ax_t.set_ylabel("computation time t_c [ms]")
    ax_t.set_title("Maze: median t_c of verified plans (band p10-p90; o verified, x failed; dotted: timeout)")
    ax_t.grid(alpha=0.3, which="both")
    ax_t.legend(loc="upper left")
    n_seeds = max(len([r for r in runs if r["method"] == methods[0] and r["walls"] == g]) for g in gaps)
    ax_s.set_ylim(0, n_seeds + 0.5)
    ax_s.set_ylabel(f"success count (of {n_seeds})")
    ax_s.set_xlabel("number of gaps")
    ax_s.set_xticks(gaps)
    ax_s.grid(alpha=0.3, axis="y")
    ax_s.legend(loc="lower left")
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return True


def load_traj(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def sample_pieces(rec):
    segs = []
    for piece in rec.get("pieces", []):
        t = np.linspace(0, piece["duration"], max(10, int(piece["duration"] * 200)))
        segs.append((piece, *plot_traj.evaluate(piece, t)))
    return segs


def traj_figure(bench, d, suite, out):
    cloud = os.path.join(d, f"world_{suite}.pcd")
    curves = []
    for m in bench["methods"]:
        base = os.path.join(d, f"traj_{suite}_{m}")
        rec = load_traj(base + ".json")
        if rec is None:
            continue
        if rec.get("status") == "ok":
            curves.append((m, rec, False))
        else:
            rej = load_traj(base + ".rejected.json")
            curves.append((m, rej if rej else rec, True))
    if not curves:
        return False
    try:
        pts = plot_traj.load_pcd(cloud)
    except (OSError, ValueError, KeyError):
        pts = np.zeros((0, 3))
    sampled = [(m, rec, rej, sample_pieces(rec)) for m, rec, rej in curves]
    allp = [s[1] for _, _, _, segs in sampled for s in segs]
    if allp:
        allp = np.concatenate(allp)
        lo, hi = allp.min(axis=0) - 1.5, allp.max(axis=0) + 1.5
        pts = pts[np.all((pts >= lo) & (pts <= hi), axis=1)]
    span = (allp.max(axis=0) - allp.min(axis=0)) if len(allp) else np.array([10, 5, 2])
    fig_w = 14 if span[0] < 60 else 18
    fig, (ax_top, ax_side) = plt.subplots(2, 1, figsize=(fig_w, 8), constrained_layout=True)
    for ax, axes, label in ((ax_top, [0, 1], "y [m]"), (ax_side, [0, 2], "z [m]")):
        if len(pts):
            ax.scatter(pts[:, axes[0]], pts[:, axes[1]], s=0.3, c="0.55", alpha=0.3, linewidths=0)
        for m, rec, rej, segs in sampled:
            c = COLORS.get(m, None)
            r, h = rec["body"]["radius"], rec["body"]["half_height"]
            Q = np.diag([r, r, h])
            yaw = 0.0
            for piece, p, v, a in segs:
                ax.plot(p[:, axes[0]], p[:, axes[1]], color=c, lw=1.0 if rej else 1.6, ls="--" if rej else "-")
                if piece["kind"] == "SE3" and not rej and len(segs) < 200:
                    for i in np.linspace(0, len(p) - 1, 3).astype(int):
                        R, yaw = plot_traj.attitude(v[i], a[i], yaw)
                        e = plot_traj.ellipse_outline(R, Q, p[i], axes)
                        ax.fill(e[:, 0], e[:, 1], color=c, alpha=0.15, lw=0.4)
        ax.set_xlabel("x [m]")
        ax.set_ylabel(label)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    summ = {(s["suite"], s["method"]): s for s in bench["summary"]}
    for m, rec, rej, _ in sampled:
        s = summ.get((suite, m), {})
        if rej or rec.get("status") != "ok":
            txt = f"{LABELS.get(m, m)}: FAILED" + (" (rejected trajectory dashed)" if rej and rec.get("pieces") else "")
        else:
            txt = (f"{LABELS.get(m, m)}: t_c {1e3 * rec['planning_time_s']:.0f} ms, "
                   f"{len(rec['pieces'])} pieces")
        if s:
            txt += f"  [{s['success']}/{s['runs']} verified]"
        ax_top.plot([], [], color=COLORS.get(m, None), ls="--" if rej else "-", label=txt)
    ax_top.legend(loc="upper right", fontsize=8)
    ax_top.set_title(f"{suite}: top view (ellipses: body on SE(3) pieces)")
    ax_side.set_title("side view")
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return True


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    d = sys.argv[1]
    try:
        with open(os.path.join(d, "summary.json")) as f:
            bench = json.load(f)
    except (OSError, ValueError) as e:
        print(f"bench_plot: {d}/summary.json: {e}", file=sys.stderr)
        return 2
    written = []
    if maze_figure(bench, os.path.join(d, "maze.png")):
        written.append("maze.png")
    for suite in bench["suites"]:
        out = os.path.join(d, f"traj_{suite}.png")
        if traj_figure(bench, d, suite, out):
            written.append(f"traj_{suite}.png")
    print(f"bench_plot: wrote {', '.join(written) if written else 'nothing'} in {d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

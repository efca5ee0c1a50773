#!/usr/bin/python3
"""Top and side view of a `tn fly` run: flown path (ground truth) over the planned path (the
tracker's active reference) and every published plan, with the obstacles.

usage: /usr/bin/python3 scripts/plot_flight.py FLY_OUT_DIR OBSTACLES OUT.png [--title T]

OBSTACLES is a PCD cloud or an STL mesh (binary or ASCII; sampled on its surface every ~3 cm).

Obstacles are the cloud's points in a slab around the flown path: |z - z_path| < 0.15 m in the
top view, |y - y_path| < 0.15 m in the side view (so a gap shows as a hole in its wall).
"""
import argparse
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_pcd(path):
    with open(path, "rb") as f:
        header = {}
        while True:
            line = f.readline()
            if not line:
                sys.exit(f"plot_flight: {path}: no DATA line in the PCD header")
            text = line.decode("ascii", "replace").strip()
            if not text or text.startswith("#"):
                continue
            key, _, val = text.partition(" ")
            header[key] = val
            if key == "DATA":
                break
        fields = header.get("FIELDS", "").split()
        sizes = [int(s) for s in header.get("SIZE", "").split()]
        n = int(header.get("POINTS", "0"))
        if header["DATA"] == "ascii":
            pts = np.loadtxt(f, ndmin=2)[:, :3]
        elif header["DATA"] == "binary" and all(s == 4 for s in sizes):
            raw = np.frombuffer(f.read(n * 4 * len(fields)), dtype="<f4").reshape(n, len(fields))
            pts = raw[:, [fields.index("x"), fields.index("y"), fields.index("z")]]
        else:
            sys.exit(f"plot_flight: {path}: unsupported PCD encoding {header['DATA']} / sizes {sizes}")
    return np.asarray(pts, dtype=float)


def read_stl(path, spacing=0.03):
    with open(path, "rb") as f:
        data = f.read()
    tris = None
    if len(data) >= 84:
        n = int(np.frombuffer(data[80:84], dtype="<u4")[0])
        if 84 + 50 * n == len(data):
            rec = np.frombuffer(data[84:], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
            tris = rec["v"].astype(float)
    if tris is None:
        v = [list(map(float, ln.split()[1:4])) for ln in data.decode("ascii", "replace").splitlines()
             if ln.strip().startswith("vertex")]
        if not v or len(v) % 3:
            sys.exit(f"plot_flight: {path}: neither a binary nor an ASCII STL")
        tris = np.array(v).reshape(-1, 3, 3)
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    rng = np.random.default_rng(0)
    k = np.maximum(1, np.ceil(area / spacing**2)).astype(int)
    idx = np.repeat(np.arange(len(tris)), k)
    r1, r2 = rng.random(len(idx)), rng.random(len(idx))
    flip = r1 + r2 > 1
    r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
    return a[idx] + r1[:, None] * (b - a)[idx] + r2[:, None] * (c - a)[idx]


def read_csv(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("fly_dir")
    ap.add_argument("cloud")
    ap.add_argument("out")
    ap.add_argument("--title", default="")
    a = ap.parse_args()

    truth = read_csv(f"{a.fly_dir}/truth.csv")
    plans = read_csv(f"{a.fly_dir}/plans.csv")
    if not truth:
        sys.exit(f"plot_flight: {a.fly_dir}/truth.csv has no samples")
    T = np.array([[float(r[k]) for k in ("t", "x", "y", "z", "rx", "ry", "rz")] for r in truth])
    gap = np.array([r["in_gap"] == "1" for r in truth])
    cloud = read_stl(a.cloud) if a.cloud.lower().endswith(".stl") else read_pcd(a.cloud)

    x0, x1 = T[:, 1].min() - 1.0, T[:, 1].max() + 1.0
    # Obstacles near the flown path: interpolate the path's y and z at each point's x.
    order = np.argsort(T[:, 1])
    keep = (cloud[:, 0] > x0) & (cloud[:, 0] < x1)
    c = cloud[keep]
    yp = np.interp(c[:, 0], T[order, 1], T[order, 2])
    zp = np.interp(c[:, 0], T[order, 1], T[order, 3])
    top = c[np.abs(c[:, 2] - zp) < 0.15]
    side = c[np.abs(c[:, 1] - yp) < 0.15]

    by_plan = {}
    for r in plans:
        by_plan.setdefault(r["plan_id"], []).append((float(r["x"]), float(r["y"]), float(r["z"])))
    # y and z ranges: the flown path and every plan, 0.5 m around; the panels' heights in proportion
    # so that both keep an equal aspect at the same x scale.
    span = {}
    for j in (2, 3):
        ys = [T[:, j]] + [np.array(pts)[:, j - 1] for pts in by_plan.values()]
        span[j] = (min(float(np.nanmin(y)) for y in ys) - 0.5, max(float(np.nanmax(y)) for y in ys) + 0.5)
    xr = (x1 - x0) - 1.0
    scale = 10.5 / max(xr, 1.0)  # inches per metre
    heights = [max(span[j][1] - span[j][0], 0.5) * scale for j in (2, 3)]
    fig_h = min(max(sum(heights) + 1.6, 4.0), 14.0)
    fig, axes = plt.subplots(2, 1, figsize=(12, fig_h), sharex=True, gridspec_kw={"height_ratios": heights})
    for ax, (i, j), obst, lab in ((axes[0], (1, 2), top[:, [0, 1]], "y [m]"), (axes[1], (1, 3), side[:, [0, 2]], "z [m]")):
        ax.scatter(obst[:, 0], obst[:, 1], s=0.3, c="0.35", label="obstacles (slab around the path)")
        for k, (pid, pts) in enumerate(by_plan.items()):
            p = np.array(pts)
            ax.plot(p[:, 0], p[:, j - 1 if j == 2 else 2], color="tab:orange", lw=0.5, alpha=0.35,
                    label="published plans" if k == 0 else None)
        ok = np.isfinite(T[:, 4])
        ax.plot(T[ok, 4], T[ok, j + 3], color="tab:blue", lw=1.4, label="planned (active reference)")
        ax.plot(T[:, i], T[:, j], color="tab:red", lw=1.0, label="flown (ground truth)")
        ax.plot(T[gap, i], T[gap, j], ".", color="tab:green", ms=1.5, label="in a gap zone")
        ax.set_ylabel(lab)
        ax.set_ylim(*span[j])
        ax.set_xlim(x0 + 0.5, x1 - 0.5)
        ax.grid(alpha=0.3)
    axes[0].set_title(a.title or "top view")
    axes[1].set_title("side view")
    axes[1].set_xlabel("x [m]")
    axes[0].legend(loc="upper right", fontsize=7, markerscale=4)
    fig.tight_layout()
    fig.savefig(a.out, dpi=130)
    print(f"plot_flight: wrote {a.out}")


if __name__ == "__main__":
    main()

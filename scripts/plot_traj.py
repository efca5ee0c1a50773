#!/usr/bin/env python3
"""Draw a threadneedle trajectory (threadneedle.trajectory/1 JSON) over its obstacles.

    plot_traj.py TRAJ.json --map WORLD.(pcd|stl) --out TRAJ.png [--title T]

Top (x-y) and side (x-z) views of the obstacle points near the path, the trajectory coloured by
piece kind (R3 blue, SE(3) red), and the body ellipsoid R*diag(r, r, h) drawn where SE(3) pieces
pass gaps (attitude from differential flatness, yaw along the velocity).
"""
import argparse
import json
import struct
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

G = 9.81


def load_pcd(path):
    with open(path, "rb") as f:
        header = {}
        while True:
            line = f.readline()
            if not line:
                raise ValueError(f"{path}: truncated PCD header")
            line = line.decode("ascii", "replace").strip()
            if not line or line.startswith("#"):
                continue
            key, _, value = line.partition(" ")
            header[key.upper()] = value.split()
            if key.upper() == "DATA":
                break
        fields = header["FIELDS"]
        sizes = [int(s) for s in header["SIZE"]]
        types = header["TYPE"]
        counts = [int(c) for c in header.get("COUNT", ["1"] * len(fields))]
        n = int(header["POINTS"][0])
        mode = header["DATA"][0]
        if mode == "ascii":
            data = np.loadtxt(f, ndmin=2)
            cols = []
            c = 0
            for name, cnt in zip(fields, counts):
                cols.append((name, c))
                c += cnt
            idx = {name: col for name, col in cols}
            return data[:, [idx["x"], idx["y"], idx["z"]]]
        if mode != "binary":
            raise ValueError(f"{path}: PCD DATA {mode} is not supported by the plot script")
        fmt = {("F", 4): "f4", ("F", 8): "f8", ("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4",
               ("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4"}
        dtype = np.dtype([(name if cnt == 1 else name, fmt[(t, s)], (cnt,) if cnt > 1 else ())
                          for name, s, t, cnt in zip(fields, sizes, types, counts)])
        arr = np.frombuffer(f.read(n * dtype.itemsize), dtype=dtype, count=n)
        return np.stack([arr["x"], arr["y"], arr["z"]], axis=1).astype(float)


def load_stl_points(path):
    with open(path, "rb") as f:
        data = f.read()
    pts = []
    if data[:5] == b"solid" and b"facet" in data[:1000]:
        for line in data.decode("ascii", "replace").splitlines():
            s = line.split()
            if len(s) == 4 and s[0] == "vertex":
                pts.append([float(s[1]), float(s[2]), float(s[3])])
        tris = np.array(pts).reshape(-1, 3, 3)
    else:
        n = struct.unpack("<I", data[80:84])[0]
        rec = np.frombuffer(data[84:84 + 50 * n], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
        tris = rec["v"].astype(float)
    # Area-weighted samples so faces show as clouds.
    out = [tris.reshape(-1, 3)]
    rng = np.random.default_rng(0)
    for tri in tris:
        area = 0.5 * np.linalg.norm(np.cross(tri[1] - tri[0], tri[2] - tri[0]))
        k = int(min(2000, area / 0.0025))
        if k > 0:
            u, v = rng.random(k), rng.random(k)
            flip = u + v > 1
            u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
            out.append(tri[0] + np.outer(u, tri[1] - tri[0]) + np.outer(v, tri[2] - tri[0]))
    return np.concatenate(out)


def evaluate(piece, t):
    c = np.array(piece["coeffs"])  # 3 x 8
    k = np.arange(8)
    p = c @ (t[None, :] ** k[:, None])
    v = c[:, 1:] @ ((k[1:, None]) * t[None, :] ** (k[1:, None] - 1))
    a = c[:, 2:] @ ((k[2:, None] * (k[2:, None] - 1)) * t[None, :] ** (k[2:, None] - 2))
    return p.T, v.T, a.T


def attitude(v, a, yaw_prev):
    zb = a + np.array([0, 0, G])
    zb /= np.linalg.norm(zb)
    yaw = np.arctan2(v[1], v[0]) if np.hypot(v[0], v[1]) > 0.1 else yaw_prev
    xc = np.array([np.cos(yaw), np.sin(yaw), 0])
    yb = np.cross(zb, xc)
    yb /= np.linalg.norm(yb)
    xb = np.cross(yb, zb)
    return np.stack([xb, yb, zb], axis=1), yaw


def ellipse_outline(R, Q, p, axes):
    # Projection of the ellipsoid {R Q x + p : |x| <= 1} onto the plane of `axes`.
    M = (R @ Q)[axes, :]
    S = M @ M.T
    w, V = np.linalg.eigh(S)
    th = np.linspace(0, 2 * np.pi, 60)
    circ = np.stack([np.cos(th), np.sin(th)])
    return (V @ np.diag(np.sqrt(np.maximum(w, 0))) @ circ).T + p[axes]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("traj")
    ap.add_argument("--map", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--title", default="")
    args = ap.parse_args()
    try:
        rec = json.load(open(args.traj))
    except (OSError, ValueError) as e:
        print(f"plot_traj: {args.traj}: {e}", file=sys.stderr)
        return 2
    try:
        pts = load_pcd(args.map) if args.map.endswith(".pcd") else load_stl_points(args.map)
    except (OSError, ValueError, KeyError) as e:
        print(f"plot_traj: {args.map}: {e}", file=sys.stderr)
        return 2
    r, h = rec["body"]["radius"], rec["body"]["half_height"]
    Q = np.diag([r, r, h])
    segs = []
    for piece in rec["pieces"]:
        t = np.linspace(0, piece["duration"], max(10, int(piece["duration"] * 200)))
        segs.append((piece, *evaluate(piece, t)))
    fig, (ax_top, ax_side) = plt.subplots(2, 1, figsize=(14, 8), constrained_layout=True)
    if segs:
        path = np.concatenate([s[1] for s in segs])
        lo, hi = path.min(axis=0) - 1.5, path.max(axis=0) + 1.5
        near = pts[np.all((pts >= lo) & (pts <= hi), axis=1)]
    else:
        near = pts
    for ax, axes, label in ((ax_top, [0, 1], "y [m]"), (ax_side, [0, 2], "z [m]")):
        ax.scatter(near[:, axes[0]], near[:, axes[1]], s=0.3, c="0.55", alpha=0.35, linewidths=0)
        yaw = 0.0
        for piece, p, v, a in segs:
            se3 = piece["kind"] == "SE3"
            ax.plot(p[:, axes[0]], p[:, axes[1]], color="tab:red" if se3 else "tab:blue", lw=1.8)
            if se3:
                for i in np.linspace(0, len(p) - 1, 7).astype(int):
                    R, yaw = attitude(v[i], a[i], yaw)
                    e = ellipse_outline(R, Q, p[i], axes)
                    ax.fill(e[:, 0], e[:, 1], color="tab:red", alpha=0.25, lw=0.6)
            elif len(v):
                _, yaw = attitude(v[-1], a[-1], yaw)
        ax.set_xlabel("x [m]")
        ax.set_ylabel(label)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    ax_top.plot([], [], color="tab:blue", label="R3 piece")
    ax_top.plot([], [], color="tab:red", label="SE(3) piece (body drawn)")
    ax_top.legend(loc="upper right")
    status = rec.get("status", "?")
    title = args.title or f"{args.traj}: {status}"
    if status == "ok":
        title += f"  t_c = {1e3 * rec['planning_time_s']:.1f} ms, {len(rec['pieces'])} pieces"
    else:
        title += f"  ({rec.get('reason', '')})"
    ax_top.set_title("top view  |  " + title)
    ax_side.set_title("side view")
    fig.savefig(args.out, dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())

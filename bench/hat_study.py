#!/usr/bin/env python3
"""Where the errors sit on the hat section (`sprayplan generate hat`), against the fillets.

    hat_study.py RUNDIR [--points FILE.csv] [--wall-height 60] [--draft 5] [--fillet-radius 6]
                 [--json]

Reads RUNDIR/samples.csv (or --points: any CSV with x,y,z,rel_error, e.g. recompute_check --dump)
and RUNDIR/guns.csv, projects every point onto the exact section (shapes.h: flanges 40 mm, top
80 mm, walls of height H leaning out by the draft, four fillets of radius r) and prints, by the
arc-length distance from the nearest fillet and by which piece the point is on:
  - the error |e| (mean, max) and its mean sign, interior points only (|x| < 200 − R, and
    farther than R from the flanges' outer edges);
  - for the guns (strip guns left out): the tilt of n_j from the exact surface normal at b_j
    in the section plane (degrees; + : n_j leans away from the nearest fillet, so the gun's
    axis slants towards it), their mean distance and time.
Standard library only.
"""
import argparse
import csv
import json
import math
import sys

R_FOOTPRINT = 16.15  # (32.5 + 65)/2 · tan 18.33°


class Section:
    """The hat's section in (y, z), from +y to −y, as lines and arcs with arc-length offsets."""

    def __init__(self, height, draft_deg, r, top=80.0, flange=40.0):
        dr = math.radians(draft_deg)
        th, foot = top / 2, top / 2 + height * math.tan(dr)
        corners = [(foot + flange, 0.0), (foot, 0.0), (th, height), (-th, height), (-foot, 0.0), (-foot - flange, 0.0)]
        self.pieces = []  # (kind, data, length, label)
        self.fillets = []  # (s_start, s_end, kind 'foot'/'top', side '+'/'-')
        labels = ["flange+", "wall+", "top", "wall-", "flange-"]
        fillet_kind = [("foot", "+"), ("top", "+"), ("top", "-"), ("foot", "-")]
        start = corners[0]
        s = 0.0
        for c in range(1, len(corners) - 1):
            p0, p1, p2 = corners[c - 1], corners[c], corners[c + 1]
            d1 = norm((p1[0] - p0[0], p1[1] - p0[1]))
            d2 = norm((p2[0] - p1[0], p2[1] - p1[1]))
            turn = math.atan2(d1[0] * d2[1] - d1[1] * d2[0], d1[0] * d2[0] + d1[1] * d2[1])
            t = r * math.tan(abs(turn) / 2)
            a = (p1[0] - t * d1[0], p1[1] - t * d1[1])
            b = (p1[0] + t * d2[0], p1[1] + t * d2[1])
            s = self._line(start, a, labels[c - 1], s)
            sign = 1 if turn > 0 else -1
            centre = (a[0] - sign * r * d1[1], a[1] + sign * r * d1[0])
            a0 = math.atan2(a[1] - centre[1], a[0] - centre[0])
            length = r * abs(turn)
            self.pieces.append(("arc", (centre, r, a0, turn), length, "fillet-" + "".join(fillet_kind[c - 1]), s))
            self.fillets.append((s, s + length) + fillet_kind[c - 1])
            s += length
            start = b
        s = self._line(start, corners[-1], labels[-1], s)
        self.length = s

    def _line(self, a, b, label, s):
        length = math.dist(a, b)
        if length > 1e-9:
            self.pieces.append(("line", (a, b), length, label, s))
        return s + length

    def project(self, y, z):
        """(arc length s, piece label, exact unit normal) of the nearest section point."""
        best = None
        for kind, data, length, label, s0 in self.pieces:
            if kind == "line":
                (ay, az), (by, bz) = data
                dy, dz = by - ay, bz - az
                u = max(0.0, min(1.0, ((y - ay) * dy + (z - az) * dz) / (length * length)))
                py, pz = ay + u * dy, az + u * dz
                s = s0 + u * length
                n = (dz / length, -dy / length)  # (along the section) × (+x): the coated side
            else:
                (cy, cz), r, a0, turn = data
                ang = math.atan2(z - cz, y - cy)
                f = wrap(ang - a0) / turn
                f = max(0.0, min(1.0, f))
                a = a0 + f * turn
                py, pz = cy + r * math.cos(a), cz + r * math.sin(a)
                s = s0 + f * length
                ty, tz = -math.sin(a) * math.copysign(1, turn), math.cos(a) * math.copysign(1, turn)
                n = (tz, -ty)
            dist = math.hypot(y - py, z - pz)
            if best is None or dist < best[0]:
                best = (dist, s, label, n)
        return best[1], best[2], best[3]

    def nearest_fillet_ahead(self, s):
        """Whether the nearest fillet (by arc length) lies at larger s."""
        best = None
        for a, b, _kind, _side in self.fillets:
            d = 0.0 if a <= s <= b else (a - s if s < a else s - b)
            if best is None or d < best[0]:
                best = (d, s < a)
        return best[1]

    def fillet_offset(self, s):
        """(signed arc distance from the nearest fillet: < 0 towards the flange or top side,
        > 0 on the wall side, 0 on it; its kind 'foot'/'top'; its side)."""
        best = None
        for a, b, kind, side in self.fillets:
            if a <= s <= b:
                return 0.0, kind, side
            d = a - s if s < a else s - b
            # The wall is between the two fillets of one side: after a foot+ / before a foot-.
            wall_side = (s > b) if (kind, side) in (("foot", "+"), ("top", "-")) else (s < a)
            signed = d if wall_side else -d
            if best is None or d < abs(best[0]):
                best = (signed, kind, side)
        return best


def norm(v):
    length = math.hypot(*v)
    return (v[0] / length, v[1] / length)


def wrap(a):
    while a > math.pi:
        a -= 2 * math.pi
    while a < -math.pi:
        a += 2 * math.pi
    return a


BINS = [(-1e9, -35), (-35, -25), (-25, -20), (-20, -15), (-15, -10), (-10, -5), (-5, -2.5), (-2.5, -1e-9),
        (0, 0), (1e-9, 2.5), (2.5, 5), (5, 10), (10, 15), (15, 20), (20, 25), (25, 35), (35, 1e9)]


def bin_of(d):
    for k, (a, b) in enumerate(BINS):
        if (a == b == 0 and d == 0) or (a < d <= b and not (a == b == 0)):
            return k
    return None


def bin_name(k):
    a, b = BINS[k]
    if a == b == 0:
        return "on fillet"
    if a <= -1e8:
        return f"< {b:g}"
    if b >= 1e8:
        return f"> {a:g}"
    return f"({max(a, -1e9):g}, {b:g}]" if a != 1e-9 else f"(0, {b:g}]"


def read(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("--points")
    ap.add_argument("--wall-height", type=float, default=60)
    ap.add_argument("--draft", type=float, default=5)
    ap.add_argument("--fillet-radius", type=float, default=6)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    sec = Section(a.wall_height, a.draft, a.fillet_radius)
    half_width = 40 + a.wall_height * math.tan(math.radians(a.draft)) + 40

    points = read(a.points or f"{a.run}/samples.csv")
    per = {}  # (kind, bin) -> [n, sum|e|, max|e|, sum e]
    near = {"all": [0, 0.0, 0.0], "within25": [0, 0.0, 0.0], "beyond25": [0, 0.0, 0.0]}
    for p in points:
        x, y, z, e = float(p["x"]), float(p["y"]), float(p["z"]), float(p["rel_error"])
        if abs(x) > 200 - R_FOOTPRINT or abs(y) > half_width - R_FOOTPRINT:
            continue
        s, label, _ = sec.project(y, z)
        d, kind, _side = sec.fillet_offset(s)
        k = bin_of(d)
        acc = per.setdefault((kind, k), [0, 0.0, 0.0, 0.0])
        acc[0] += 1
        acc[1] += abs(e)
        acc[2] = max(acc[2], abs(e))
        acc[3] += e
        for key in ("all", "within25" if abs(d) <= 25 else "beyond25"):
            near[key][0] += 1
            near[key][1] += abs(e)
            near[key][2] = max(near[key][2], abs(e))

    guns = read(f"{a.run}/guns.csv")
    gper = {}  # (kind, bin) -> [n, sum tilt, max |tilt|, sum d, sum t]
    for g in guns:
        if g.get("on_strip") == "1":
            continue
        bx, by, bz = float(g["base_x"]), float(g["base_y"]), float(g["base_z"])
        if abs(bx) > 200 - R_FOOTPRINT:
            continue
        s, label, n = sec.project(by, bz)
        d, kind, side = sec.fillet_offset(s)
        dy, dz = float(g["dir_y"]), float(g["dir_z"])
        # The section's tangent towards increasing s is n turned by +90°: (−n_z, n_y).
        t = (-n[1], n[0])
        along, up = dy * t[0] + dz * t[1], dy * n[0] + dz * n[1]
        fillet_ahead = sec.nearest_fillet_ahead(s)
        # + : n_j leans away from the fillet, so the gun stands farther from it and its axis
        # slants towards it (what averaging with the other side of the fillet does).
        signed = math.degrees(math.atan2(-along if fillet_ahead else along, up))
        k = bin_of(d)
        acc = gper.setdefault((kind, k), [0, 0.0, 0.0, 0.0, 0.0])
        acc[0] += 1
        acc[1] += signed
        acc[2] = max(acc[2], abs(signed))
        acc[3] += float(g["distance_mm"])
        acc[4] += float(g["time_s"])

    out = {"errors": [], "guns": [], "near": {k: {"count": v[0], "mean": v[1] / max(v[0], 1), "max": v[2]}
                                             for k, v in near.items()}}
    for kind in ("foot", "top"):
        for k in range(len(BINS)):
            if (kind, k) in per:
                n, se, me, s_e = per[(kind, k)]
                out["errors"].append({"fillet": kind, "offset_mm": bin_name(k), "count": n, "mean_abs": se / n,
                                      "max_abs": me, "mean_signed": s_e / n})
            if (kind, k) in gper:
                n, st, mt, sd, stt = gper[(kind, k)]
                out["guns"].append({"fillet": kind, "offset_mm": bin_name(k), "count": n, "mean_tilt_deg": st / n,
                                    "max_abs_tilt_deg": mt, "mean_distance_mm": sd / n, "mean_time_s": stt / n})
    if a.json:
        json.dump(out, sys.stdout, indent=1)
        return
    print(f"{a.run}: points interior {near['all'][0]}: mean {100 * out['near']['all']['mean']:.3f} %, "
          f"max {100 * near['all'][2]:.3f} %; within 25 mm of a fillet: mean {100 * out['near']['within25']['mean']:.3f} %, "
          f"max {100 * near['within25'][2]:.3f} %; beyond: mean {100 * out['near']['beyond25']['mean']:.3f} %, "
          f"max {100 * near['beyond25'][2]:.3f} %")
    print("offset from the fillet: < 0 on the flange (foot) or top (top) side, > 0 on the wall")
    print(f"{'fillet':6} {'offset mm':>12} {'pts':>5} {'mean|e|%':>9} {'max|e|%':>8} {'mean e%':>8} |"
          f" {'guns':>4} {'tilt°':>6} {'max|tilt|°':>10} {'d mm':>6} {'t s':>6}")
    for kind in ("foot", "top"):
        for k in range(len(BINS)):
            e = per.get((kind, k))
            g = gper.get((kind, k))
            if not e and not g:
                continue
            es = (f"{e[0]:5d} {100 * e[1] / e[0]:9.3f} {100 * e[2]:8.3f} {100 * e[3] / e[0]:8.3f}" if e
                  else f"{'':5} {'':9} {'':8} {'':8}")
            gs = (f"{g[0]:4d} {g[1] / g[0]:6.2f} {g[2]:10.2f} {g[3] / g[0]:6.1f} {g[4] / g[0]:6.3f}" if g else "")
            print(f"{kind:6} {bin_name(k):>12} {es} | {gs}")


if __name__ == "__main__":
    main()

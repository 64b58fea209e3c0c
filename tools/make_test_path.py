#!/usr/bin/python3
"""Synthetic urban drive for loop-detector tests: KITTI-format poses + 10 Hz times.

    /usr/bin/python3 tools/make_test_path.py --out /tmp/urban_poses.txt --times /tmp/urban_times.txt --seed 0

The drive is built to contain what fools loop detectors, each on its own street where possible:
  * true loops: streets driven again in the same direction in the same lane;
  * parallel lanes 3.5 m, 5 m and 7 m beside an earlier pass, same direction (the same facades,
    seen from a shifted viewpoint);
  * a road that parts from an old street at 10 degrees (the car leaves it slowly);
  * a road that merges into an old street at 10 degrees and follows it;
  * a crossing of an old street at 90 degrees (positions meet, views do not).
Geometry (fixed, metres; x right/east, z forward/north at the start, y down, ground y = const):
a 240 x 250 m block (streets A north at x = 0, B east at z = 250, C south at x = 240, D west at
z = 0) is driven once, then its streets are revisited in the ways above, with new streets K, L, M,
N and the merge approach south and west of it (~3.6 km).
The car is a kinematic unicycle following the route with pure pursuit, integrated at 100 Hz:
yaw rate <= 0.6 rad/s, its change <= 1.0 rad/s^2 (smooth turns), acceleration -2.0..+1.2 m/s^2,
cruise speed per leg drawn from 9.5-12 m/s, 6 m/s (min) into sharp turns. --seed draws the cruise
speeds and a slow lateral wander of the driven line (+-0.15 m), so revisits in the same lane are
within a few decimetres of the first pass, not on it. The camera is level (no pitch/roll).
Poses: camera-to-world [R|t], 12 numbers per line, camera z = heading, y = down, x = right.
Also writes OUT's segment table (--segments, TSV: leg, kind, first/last frame, length, speed,
measured distance/angle to the earlier pass) and prints it.
"""
import argparse, math, sys
import numpy as np

W, H = 240.0, 250.0          # block size [m]
LANE_RAMP = 40.0             # length of a lane change [m]


def ddeg(a):
    return np.array([math.sin(math.radians(a)), math.cos(math.radians(a))])   # heading (deg from +z to +x)


def route():
    """legs: (name, kind, points [(x, z)...], lateral offset to the right at start/end [m])"""
    P_part = np.array([W - 70.0, 0.0])                        # D: where the 10-degree road leaves
    Q_part = P_part + 150.0 * ddeg(-90.0 - 10.0)              # 10 deg left of westbound
    M_merge = np.array([170.0, H])                            # B: where the 10-degree road joins
    S_merge = M_merge - 100.0 * ddeg(90.0 - 10.0)             # approach from 10 deg right of eastbound
    legs = [
        ('A1', 'new', [(0, 0), (0, H)], 0, 0),
        ('B1', 'new', [(0, H), (W, H)], 0, 0),
        ('C1', 'new', [(W, H), (W, 0)], 0, 0),
        ('D1', 'new', [(W, 0), (0, 0)], 0, 0),
        ('A2', 'loop same lane as A1', [(0, 0), (0, H)], 0, 0),
        ('B2', 'parallel 3.5 m beside B1', [(0, H), (W, H)], 3.5, 3.5),
        ('C2a', 'parallel 5 m beside C1', [(W, H), (W, 90)], 5.0, 5.0),
        ('C2b', 'lane change 5 m -> 0 m (C1)', [(W, 90), (W, 90 - LANE_RAMP)], 5.0, 0.0),
        ('C2c', 'loop same lane as C1', [(W, 90 - LANE_RAMP), (W, 0)], 0, 0),
        ('D2', 'loop same lane as D1', [(W, 0), tuple(P_part)], 0, 0),
        ('P10', 'parts from D1 at 10 deg', [tuple(P_part), tuple(Q_part)], 0, 0),
        ('K', 'new', [tuple(Q_part), (Q_part[0], -170.0)], 0, 0),
        ('L', 'new', [(Q_part[0], -170.0), (-80.0, -170.0)], 0, 0),
        ('M', 'new', [(-80.0, -170.0), (-80.0, 140.0)], 0, 0),
        ('X90', 'new, crosses A1/A2 at 90 deg', [(-80.0, 140.0), (90.0, 140.0)], 0, 0),
        ('N', 'new', [(90.0, 140.0), (90.0, 215.0), tuple(S_merge)], 0, 0),
        ('M10', 'new, merges into B1 at 10 deg', [tuple(S_merge), tuple(M_merge)], 0, 0),
        ('B3', 'loop same lane as B1 (after the merge)', [tuple(M_merge), (W, H)], 0, 0),
        ('C3', 'loop same lane as C1', [(W, H), (W, 0)], 0, 0),
        ('D3', 'parallel 7 m beside D1', [(W, 0), (0, 0)], 7.0, 7.0),
        ('A3', 'loop same lane as A1', [(0, 0), (0, 100.0)], 0, 0),
    ]
    return legs


def right_of(t):
    return np.array([t[1], -t[0]])


def reference(legs, wander, step=0.25):
    """dense reference line (N x 2), leg index per point. Consecutive legs meet at the crossing of
    their (offset) lines when they turn by more than 20 deg, otherwise end-to-start."""
    segs = []                                   # (a, b, off_a, off_b, leg index) per straight piece
    for li, (_, _, pts, o0, o1) in enumerate(legs):
        pts = [np.array(p, float) for p in pts]
        L = sum(np.linalg.norm(pts[k + 1] - pts[k]) for k in range(len(pts) - 1))
        acc = 0.0
        for k in range(len(pts) - 1):
            l = np.linalg.norm(pts[k + 1] - pts[k])
            oa = o0 + (o1 - o0) * acc / L; ob = o0 + (o1 - o0) * (acc + l) / L
            acc += l
            t = (pts[k + 1] - pts[k]) / l
            segs.append([pts[k] + oa * right_of(t), pts[k + 1] + ob * right_of(t), li])
    for k in range(len(segs) - 1):              # trim/extend to the crossing of consecutive lines
        a0, a1, _ = segs[k]; b0, b1, _ = segs[k + 1]
        ta = (a1 - a0) / np.linalg.norm(a1 - a0); tb = (b1 - b0) / np.linalg.norm(b1 - b0)
        cross = ta[0] * tb[1] - ta[1] * tb[0]
        if abs(cross) > math.sin(math.radians(20)):
            u = ((b0 - a0)[0] * tb[1] - (b0 - a0)[1] * tb[0]) / cross
            X = a0 + u * ta
            segs[k][1] = X; segs[k + 1][0] = X
    pts, leg = [], []
    for a, b, li in segs:
        n = max(1, int(math.ceil(np.linalg.norm(b - a) / step)))
        for j in range(n):
            pts.append(a + (b - a) * j / n); leg.append(li)
    pts.append(segs[-1][1]); leg.append(segs[-1][2])
    R = np.array(pts); leg = np.array(leg)
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(R, axis=0), axis=1))]
    T = np.gradient(R, axis=0); T /= np.linalg.norm(T, axis=1)[:, None] + 1e-12
    R = R + wander(s)[:, None] * np.c_[T[:, 1], -T[:, 0]]       # slow lateral wander of the driver
    return R, leg, s


def drive(R, leg, s, cruise, dt=0.01, out_every=10):
    """pure pursuit along R; returns per output frame (x, z, yaw, v, reference index)"""
    head = np.arctan2(np.gradient(R[:, 0]), np.gradient(R[:, 1]))
    p = R[0].copy(); yaw = float(head[0]); v = 6.0; om = 0.0; i = 0
    W_MAX, DW_MAX, A_UP, A_DN, V_MIN = 0.6, 1.0, 1.2, 2.0, 6.0
    out = []
    k = 0
    while True:
        j1 = min(len(R), i + 400)
        i = i + int(np.argmin(np.linalg.norm(R[i:j1] - p, axis=1)))      # progress only forwards
        if s[-1] - s[i] < 0.5:
            break
        if k % out_every == 0:
            out.append((p[0], p[1], yaw, v, i))
        Ld = 4.0 + 0.6 * v
        it = min(len(R) - 1, int(np.searchsorted(s, s[i] + Ld)))
        d = R[it] - p
        alpha = math.atan2(d[0], d[1]) - yaw
        alpha = (alpha + math.pi) % (2 * math.pi) - math.pi
        om_cmd = float(np.clip(v * 2.0 * math.sin(alpha) / max(Ld, 1e-3), -W_MAX, W_MAX))
        om += float(np.clip(om_cmd - om, -DW_MAX * dt, DW_MAX * dt))
        # speed: cruise of the leg, slower before turns of the reference within the next 20 m + 2 s
        ia = min(len(R) - 1, int(np.searchsorted(s, s[i] + 20.0 + 2.0 * v)))
        seg = head[i:ia + 1]
        turn = float(np.max(np.abs(np.angle(np.exp(1j * (seg - head[i])))))) if len(seg) else 0.0
        vt = cruise[leg[i]]
        if turn > math.radians(45):
            vt = V_MIN
        elif turn > math.radians(15):
            vt = min(vt, 8.0)
        vt = min(vt, max(V_MIN, W_MAX / max(abs(om_cmd) / max(v, 1e-3), 1e-6) * 0.9))
        v += float(np.clip(vt - v, -A_DN * dt, A_UP * dt))
        yaw += om * dt
        p = p + v * dt * np.array([math.sin(yaw), math.cos(yaw)])
        k += 1
    return np.array(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--out', required=True, help='pose file to write (KITTI format)')
    ap.add_argument('--times', required=True, help='times file to write (one time [s] per pose, 10 Hz)')
    ap.add_argument('--segments', default='', help='segment table (TSV); default OUT with _segments.tsv')
    ap.add_argument('--seed', type=int, default=0)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    legs = route()
    cruise = rng.uniform(9.5, 12.0, len(legs))
    amp = rng.uniform(0.03, 0.05, 3); lam = rng.uniform(60.0, 200.0, 3); ph = rng.uniform(0, 2 * np.pi, 3)
    wander = lambda s: sum(amp[k] * np.sin(2 * np.pi * s / lam[k] + ph[k]) for k in range(3))
    R, leg, s = reference(legs, wander)
    F = drive(R, leg, s, cruise)
    x, z, yaw, v, ri = F[:, 0], F[:, 1], F[:, 2], F[:, 3], F[:, 4].astype(int)
    n = len(F)
    with open(a.out, 'w') as f:
        for k in range(n):
            c, sn = math.cos(yaw[k]), math.sin(yaw[k])
            T = [c, 0.0, sn, x[k], 0.0, 1.0, 0.0, 0.0, -sn, 0.0, c, z[k]]   # columns: x right, y down, z fwd
            f.write(' '.join('%e' % u for u in T) + '\n')
    with open(a.times, 'w') as f:
        for k in range(n):
            f.write('%e\n' % (0.1 * k))
    # ---- segment table, with what the frames measure against the earlier drive ----
    fl = leg[ri]
    xy = np.c_[x, z]
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))]
    rows = []
    for li, (name, kind, _, _, _) in enumerate(legs):
        idx = np.nonzero(fl == li)[0]
        if not len(idx):
            continue
        dist, dang = [], []
        for k in idx:
            early = arc < arc[k] - 300.0                    # the drive's past, >= 300 m back (not the last corner)
            if not early.any():
                continue
            d = np.linalg.norm(xy[early] - xy[k], axis=1)
            j = int(np.nonzero(early)[0][np.argmin(d)])
            dist.append(float(d.min()))
            dang.append(abs(math.degrees((yaw[k] - yaw[j] + math.pi) % (2 * math.pi) - math.pi)))
        L = arc[idx[-1]] - arc[idx[0]]
        if dist:
            dd = np.array(dist); aa = np.array(dang)
            meas = '%.2f\t%.2f\t%.2f\t%.1f' % (dd.min(), np.median(dd), dd.max(), np.median(aa))
        else:
            meas = '-\t-\t-\t-'
        rows.append('%s\t%s\t%d\t%d\t%.0f\t%.1f\t%s' % (name, kind, idx[0], idx[-1], L, v[idx].mean(), meas))
    hdr = ('leg\tkind\tfirst_frame\tlast_frame\tlength_m\tmean_speed_mps\t'
           'dist_to_earlier_min_m\tdist_median_m\tdist_max_m\theading_diff_median_deg')
    seg_path = a.segments or (a.out.rsplit('.', 1)[0] + '_segments.tsv')
    with open(seg_path, 'w') as f:
        f.write(hdr + '\n' + '\n'.join(rows) + '\n')
    print(hdr.replace('\t', ' | '))
    for r in rows:
        print(r.replace('\t', ' | '))
    dyaw = np.diff(np.unwrap(yaw)) / 0.1
    print('%d frames (%.1f s at 10 Hz), %.0f m, speed %.1f-%.1f m/s (mean %.1f), max |yaw rate| %.2f rad/s '
          '-> %s, %s, %s' % (n, n * 0.1, arc[-1], v.min(), v.max(), v.mean(), np.abs(dyaw).max(),
                             a.out, a.times, seg_path), file=sys.stderr)


if __name__ == '__main__':
    main()

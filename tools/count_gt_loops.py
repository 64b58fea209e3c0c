#!/usr/bin/env python3
"""Count the frames of a KITTI-format trajectory that are true revisits (loop-closure queries).

A frame i counts as a revisit if there is an EARLIER frame j with
    t_i - t_j            >= --min-dt   (default 10 s)
    path length j -> i   >= --min-path (default 25 m, sum of |p_k+1 - p_k| over the frames in between)
    |p_i - p_j|          <= --radius   (default 4 m)
Positions p are the translation column of each pose line (values 3, 7, 11 of the 12 numbers,
0-based), i.e. 3-D camera centres. Path length is measured on the frames present in the file,
so a strided sequence gives a (slightly) shorter path than the full one.

    python3 tools/count_gt_loops.py POSES.txt [--times TIMES.txt]
    python3 tools/count_gt_loops.py data/kitti_demo/poses/00.txt \
        --times data/kitti_demo/sequences/00/times.txt

Without --times, frames are assumed 0.1 s apart (KITTI is ~10 Hz). Needs only numpy.
Prints frames, revisit frames, first revisit frame; --list also prints every revisit frame
with its closest qualifying earlier frame and their distance.
"""
import argparse
import sys

import numpy as np


def load_positions(path):
    P = np.loadtxt(path, dtype=np.float64, ndmin=2)
    if P.shape[1] != 12:
        sys.exit('%s: expected 12 numbers per line, got %d' % (path, P.shape[1]))
    return P[:, [3, 7, 11]]


def revisit_frames(pos, times, radius=4.0, min_dt=10.0, min_path=25.0):
    """Return a list of (i, j, dist) for every revisit frame i; j = closest qualifying earlier frame."""
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))]
    out = []
    for i in range(1, len(pos)):
        ok = (times[i] - times[:i] >= min_dt) & (arc[i] - arc[:i] >= min_path)
        if not ok.any():
            continue
        d = np.linalg.norm(pos[:i] - pos[i], axis=1)
        d[~ok] = np.inf
        j = int(np.argmin(d))
        if d[j] <= radius:
            out.append((i, j, float(d[j])))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('poses', help='KITTI poses file (12 numbers per line, camera-to-world)')
    ap.add_argument('--times', help='one timestamp [s] per pose line; default 0.1 s steps')
    ap.add_argument('--radius', type=float, default=4.0, help='max distance [m] (default 4)')
    ap.add_argument('--min-dt', type=float, default=10.0, help='min time gap [s] (default 10)')
    ap.add_argument('--min-path', type=float, default=25.0, help='min path length [m] (default 25)')
    ap.add_argument('--list', action='store_true', help='print every revisit frame')
    a = ap.parse_args()

    pos = load_positions(a.poses)
    times = np.loadtxt(a.times, dtype=np.float64).reshape(-1) if a.times else np.arange(len(pos)) * 0.1
    if len(times) != len(pos):
        sys.exit('times (%d) and poses (%d) differ in length' % (len(times), len(pos)))
    rv = revisit_frames(pos, times, a.radius, a.min_dt, a.min_path)
    print('%s: frames %d, revisit frames %d, first revisit frame %s' %
          (a.poses, len(pos), len(rv), rv[0][0] if rv else '-'))
    if a.list:
        for i, j, d in rv:
            print('%d %d %.2f' % (i, j, d))


if __name__ == '__main__':
    main()

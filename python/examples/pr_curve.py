#!/usr/bin/env python3
"""Precision / recall over detector.alpha on the shipped demo, drawn with matplotlib.

    PYTHONPATH=build/python /usr/bin/python3 python/examples/pr_curve.py --out pr_alpha.png

One line per verification.min_inliers, one point per alpha. Features, the vocabulary, database
queries and verifications are computed once and shared by every setting.
"""
import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import loopdetect

root = pathlib.Path(__file__).resolve().parents[2]
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--config", default=str(root / "config" / "sample.yaml"))
parser.add_argument("--alpha", default="0.05:0.95:0.1", help="start:stop:step or v1,v2,...")
# On the demo the inlier threshold moves the curve far more than alpha does.
parser.add_argument("--min-inliers", default="20,35,50", help="comma-separated values, one line each")
parser.add_argument("--out", default="pr_alpha.png")
args = parser.parse_args()

inliers = [int(v) for v in args.min_inliers.split(",")]
result = loopdetect.sweep(config=args.config, params={"verification.min_inliers": inliers, "detector.alpha": args.alpha})
for n in inliers:
    points = [p for p in result["points"] if p["values"]["verification.min_inliers"] == str(n)]
    plt.plot([p["recall"] for p in points], [p["precision"] for p in points], "o-", label=f"min_inliers {n}")
    for p in points:
        print(f'{p["setting"]:48s} TP {p["tp"]:3d} FP {p["fp"]:3d} precision {p["precision"]:.3f} recall {p["recall"]:.3f}')
print(f'best recall at 100% precision: {result["best_recall_at_full_precision"]:.3f} ({result["best_recall_at_full_precision_setting"]})')
plt.xlabel("recall")
plt.ylabel("precision")
plt.title(f"alpha {args.alpha} on {pathlib.Path(args.config).name}")
plt.xlim(0, 1)
plt.ylim(0, 1.05)
plt.grid(True)
plt.legend()
plt.savefig(args.out, dpi=100)
print(f"wrote {args.out}")

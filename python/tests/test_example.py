"""python/examples/pr_curve.py runs and draws its PNG."""
import os
import subprocess
import sys

from conftest import SOURCE_DIR


def test_pr_curve_example_writes_a_png(tmp_path):
    png = tmp_path / "pr.png"
    subprocess.run([sys.executable, str(SOURCE_DIR / "python" / "examples" / "pr_curve.py"), "--alpha", "0.1:0.5:0.2", "--min-inliers", "25,50",
                    "--out", str(png)], check=True, env=dict(os.environ, MPLBACKEND="Agg"), stdout=subprocess.DEVNULL)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

"""loopdetect.run / sweep / SweepSequence against the CLI's files for the same configuration."""
import json
import subprocess

import pytest

import loopdetect
from conftest import SAMPLE_CONFIG, cli_path, read_csv


def test_run_returns_metrics_json_and_writes_the_cli_files(cli_run, tmp_path):
    out = tmp_path / "run"
    metrics = loopdetect.run(config=SAMPLE_CONFIG, out=str(out))
    expected = json.loads((cli_run / "metrics.json").read_text())
    for key in ("tp", "fp", "fn", "frames", "gt_loop_frames", "ignored", "fp_by_distance", "ground_truth"):
        assert metrics[key] == expected[key], key
    for key in ("precision", "recall", "f1"):
        assert metrics[key] == pytest.approx(expected[key], abs=1e-6)
    for which in ("true_loops", "all_loops"):
        got, want = metrics["pose_error"][which], expected["pose_error"][which]
        assert got["loops"] == want["loops"] and got["loops_with_pose"] == want["loops_with_pose"]
        assert got["rotation_deg"]["median"] == pytest.approx(want["rotation_deg"]["median"], abs=1e-4)
    # The same code as the CLI: the same files.
    assert (out / "loops.csv").read_bytes() == (cli_run / "loops.csv").read_bytes()
    assert (out / "metrics.json").read_bytes() == (cli_run / "metrics.json").read_bytes()
    assert metrics["statuses"]["loop"] == sum(r["status"] == "loop" for r in read_csv(cli_run / "loops.csv"))
    assert metrics["num_frames"] == 413


def test_run_errors(tmp_path):
    with pytest.raises(OSError, match="nope.yaml"):
        loopdetect.run(config=str(tmp_path / "nope.yaml"), out=str(tmp_path / "o"))
    with pytest.raises(OSError, match="no_such_root"):
        loopdetect.run(config=SAMPLE_CONFIG, out=str(tmp_path / "o"), dataset_root=str(tmp_path / "no_such_root"))


@pytest.fixture(scope="module")
def cli_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli_sweep")
    subprocess.run([cli_path(), "sweep", "--config", SAMPLE_CONFIG, "--set", "verification.min_inliers=25",
                    "--param", "detector.alpha=0.1:0.5:0.2", "--param", "detector.k=0,1", "--out", str(out)],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return out


def test_sweep_gives_the_cli_pr_csv_and_summary(cli_sweep, tmp_path):
    out = tmp_path / "sweep"
    result = loopdetect.sweep(config=SAMPLE_CONFIG, set={"verification.min_inliers": 25},
                              params={"detector.alpha": "0.1:0.5:0.2", "detector.k": [0, 1]}, out=str(out))
    rows = read_csv(cli_sweep / "pr.csv")
    assert result["settings"] == len(rows) == 6
    for point, row in zip(result["points"], rows):
        assert point["values"] == {"detector.alpha": row["detector.alpha"], "detector.k": row["detector.k"]}
        assert (point["tp"], point["fp"], point["fn"]) == (int(row["tp"]), int(row["fp"]), int(row["fn"]))
        assert point["precision"] == pytest.approx(float(row["precision"]), abs=1e-6)
        assert point["fp_by_distance"]["radius_to_6m"] == int(row["fp_radius_to_6m"])
    summary = json.loads((cli_sweep / "summary.json").read_text())
    for key in ("best_recall_at_full_precision_setting", "best_f1_setting", "ground_truth", "verifications"):
        assert result[key] == summary[key], key
    for key in ("best_recall_at_full_precision", "best_f1", "area_under_pr_curve"):
        assert result[key] == pytest.approx(summary[key], abs=1e-9)
    assert (out / "pr.csv").read_bytes() == (cli_sweep / "pr.csv").read_bytes()
    # Without out: the numbers only.
    again = loopdetect.sweep(SAMPLE_CONFIG, ["detector.alpha=0.3"], set=["verification.min_inliers=25"], threads=1)
    assert again["points"][0]["tp"] == result["points"][2]["tp"]


def test_sweep_setting_is_a_run_with_set(cli_run, tmp_path):
    """One setting of a SweepSequence gives what `run --set` gives (here: the sample config itself)."""
    sequence = loopdetect.SweepSequence(config=SAMPLE_CONFIG)
    assert len(sequence) == 413
    metrics = sequence.evaluate({"detector.alpha": 0.3})
    expected = json.loads((cli_run / "metrics.json").read_text())
    assert (metrics["tp"], metrics["fp"], metrics["fn"]) == (expected["tp"], expected["fp"], expected["fn"])
    rows = read_csv(cli_run / "loops.csv")
    replayed = sequence.replay()
    assert [(r.status, r.match) for r in replayed] == [(row["status"], int(row["match"])) for row in rows]
    assert sequence.replay_stats["reused"] > 0  # the second replay reused the first one's verifications
    with pytest.raises(ValueError, match="only detector"):
        sequence.evaluate({"features.num_features": 500})
    with pytest.raises(ValueError, match="direct_index_levels_up"):
        sequence.evaluate(["detector.direct_index_levels_up=9"])
    with pytest.raises(ValueError, match="alpha must be >= 0"):
        sequence.evaluate({"detector.alpha": -1})

"""Odometry from Python: mode 'localise' with each frame's camera-to-world pose gives the metric loop
pose. Oracles: the CLI reading the same poses from dataset.odometry_file (its own KITTI reader),
and the true relative pose of each loop computed here from the demo's poses."""
import subprocess

import numpy as np
import pytest

import loopdetect
from conftest import DEMO_SEQUENCE, SAMPLE_CONFIG, cli_path, read_csv

POSES = DEMO_SEQUENCE.parents[1] / "poses" / "00.txt"
# The demo's loops need fewer inliers in this mode than the shipped 50 (frames ~10 m apart).
SETTINGS = {"detector.mode": "localise", "verification.min_inliers": 25}


@pytest.fixture(scope="module")
def poses():
    """Camera-to-world (3, 4) per frame, KITTI's lines (the true poses stand in for odometry)."""
    return np.loadtxt(POSES).reshape(-1, 3, 4)


@pytest.fixture(scope="module")
def cli_odometry_loops(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli_odometry")
    command = [cli_path(), "run", "--config", SAMPLE_CONFIG, "--out", str(out), "--set", f"dataset.odometry_file={POSES}"]
    for key, value in SETTINGS.items():
        command += ["--set", f"{key}={value}"]
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return read_csv(out / "loops.csv")


@pytest.fixture(scope="module")
def processed(demo_frames, poses):
    detector = loopdetect.Detector(config=SAMPLE_CONFIG, set=SETTINGS)
    # Every other frame as (4, 4), to take both shapes.
    results = []
    for i, (image, t) in enumerate(demo_frames):
        pose = poses[i] if i % 2 else np.vstack([poses[i], [0.0, 0.0, 0.0, 1.0]])
        results.append(detector.process(image, t, odometry=pose))
    return results


def quaternion_matrix(w, x, y, z):
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_odometry_gives_the_cli_decisions_and_metric_poses(processed, cli_odometry_loops):
    assert len(processed) == len(cli_odometry_loops)
    metric = 0
    for r, row in zip(processed, cli_odometry_loops):
        assert (r.status, r.match, r.candidate) == (row["status"], int(row["match"]), int(row["candidate"])), r.query
        assert r.has_metric_pose == (row["has_metric_pose"] == "1"), r.query
        if not r.has_metric_pose:
            assert r.metric_rotation is None and r.metric_translation is None and r.metric_covariance is None
            continue
        metric += 1
        assert r.localisation_metric
        # loops.csv writes 4 decimals of the translation and 6 of the quaternion.
        np.testing.assert_allclose(r.metric_translation, [float(row[k]) for k in ("metric_tx", "metric_ty", "metric_tz")], atol=6e-5)
        q = [float(row[k]) for k in ("metric_qw", "metric_qx", "metric_qy", "metric_qz")]
        np.testing.assert_allclose(r.metric_rotation, quaternion_matrix(*q), atol=1e-5)
        # The covariance: loops.csv's upper triangle (6 significant digits), symmetric, positive.
        C = r.metric_covariance
        assert C.shape == (6, 6)
        np.testing.assert_array_equal(C, C.T)
        assert np.all(np.linalg.eigvalsh(C) > 0), r.query
        axes = ("rx", "ry", "rz", "tx", "ty", "tz")
        for i in range(6):
            for j in range(i, 6):
                np.testing.assert_allclose(C[i, j], float(row[f"metric_cov_{axes[i]}_{axes[j]}"]), rtol=1e-5, atol=1e-300)
    assert metric >= 3


def test_metric_loop_pose_is_the_true_relative_pose(processed, poses):
    loops = [r for r in processed if r.status == "loop"]
    assert len(loops) >= 3
    for r in loops:
        assert r.has_metric_pose
        R = r.metric_rotation
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
        # X_candidate = R X_query + t from the true camera-to-world poses of query and candidate.
        Rq, cq = poses[r.query][:, :3], poses[r.query][:, 3]
        Rc, cc = poses[r.candidate][:, :3], poses[r.candidate][:, 3]
        R_true, t_true = Rc.T @ Rq, Rc.T @ (cq - cc)
        angle = np.degrees(np.arccos(np.clip((np.trace(R.T @ R_true) - 1) / 2, -1, 1)))
        # The demo's frames are ~10 m apart and small (the old frames' points are triangulated
        # over a long base at low resolution): within 2 degrees and 2 m, where the identity or a
        # unit translation would be off by the loop's own turn and baseline.
        assert angle < 2.0, r.query
        assert np.linalg.norm(r.metric_translation - t_true) < 2.0, r.query
        assert r.loop_distance >= 0 and r.path_offset >= 0


def test_without_odometry_there_is_no_metric_pose(demo_frames):
    detector = loopdetect.Detector(config=SAMPLE_CONFIG, set=SETTINGS)
    for image, t in demo_frames[:60]:
        r = detector.process(image, t)
        assert not r.has_metric_pose and r.metric_rotation is None and r.metric_translation is None


def test_bad_odometry_raises_value_error_naming_it(demo_frames, poses):
    detector = loopdetect.Detector(config=SAMPLE_CONFIG, set=SETTINGS)
    image, t = demo_frames[0]
    keypoints, descriptors = loopdetect.extract_features(image, config=SAMPLE_CONFIG)
    scaled = poses[0].copy()
    scaled[:, :3] *= 1.1
    mirrored = poses[0].copy()
    mirrored[:, 0] *= -1.0
    nan = poses[0].copy()
    nan[1, 3] = np.nan
    bad_row = np.vstack([poses[0], [0.0, 0.0, 1.0, 1.0]])
    cases = [(np.eye(3), "shape"), (poses[0].reshape(-1), "shape"), ("pose", "numeric"), (scaled, "not a rotation"),
             (mirrored, "not a rotation"), (nan, "not finite"), (bad_row, "last row")]
    for bad, message in cases:
        for call in (lambda: detector.process_features(keypoints, descriptors, t, odometry=bad),
                     lambda: detector.process_keyframe(5, keypoints, descriptors, t, odometry=bad),
                     lambda: detector.add_keyframe(5, keypoints, descriptors, t, odometry=bad),
                     lambda: detector.query(keypoints, descriptors, t, odometry=bad),
                     lambda: detector.process(image, t, odometry=bad)):
            with pytest.raises(ValueError, match="odometry") as error:
                call()
            assert message in str(error.value)
    assert len(detector) == 0  # nothing was added
    detector.add_keyframe(5, keypoints, descriptors, t, odometry=poses[0])
    assert len(detector) == 1

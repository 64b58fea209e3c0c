"""loopdetect.Detector against the CLI's loops.csv of the same configuration."""
import os

import numpy as np
import pytest

import loopdetect
from conftest import DEMO_VOCABULARY, SAMPLE_CONFIG


def assert_same_as_csv(results, rows):
    assert len(results) == len(rows)
    for r, row in zip(results, rows):
        assert r.query == int(row["frame"])
        assert r.status == row["status"], r.query
        assert r.match == int(row["match"]), r.query
        assert r.inliers == int(row["inliers"]), r.query
        assert r.candidate == int(row["candidate"]), r.query
        assert r.features == int(row["features"]), r.query
        assert r.score == pytest.approx(float(row["score"]), rel=1e-5, abs=1e-6)
        assert r.nss == pytest.approx(float(row["nss"]), rel=1e-5, abs=1e-6)
        assert r.has_pose == (row["has_pose"] == "1")
        q = [float(row[k]) for k in ("rotation_qw", "rotation_qx", "rotation_qy", "rotation_qz")]
        np.testing.assert_allclose(r.rotation_quaternion, q, atol=2e-6)
        c = [float(row[k]) for k in ("match_center_x", "match_center_y", "match_center_z")]
        np.testing.assert_allclose(r.match_center, c, atol=2e-4)


@pytest.fixture(scope="module")
def processed(demo_frames):
    det = loopdetect.Detector(config=SAMPLE_CONFIG)
    returned = [det.process(image, t) for image, t in demo_frames]
    return det, returned


def test_process_gives_the_cli_loops_csv(processed, cli_loops):
    det, returned = processed
    assert_same_as_csv(returned, cli_loops)
    assert_same_as_csv(det.results(), cli_loops)
    assert len(det) == det.num_frames == len(cli_loops)
    assert sum(r.status == "loop" for r in returned) > 0


def test_loops_are_the_loop_rows(processed, cli_loops):
    det, _ = processed
    expected = [(int(r["frame"]), int(r["match"])) for r in cli_loops if r["status"] == "loop"]
    assert [(r.query, r.match) for r in det.loops()] == expected
    assert det.stats()["loops"] == len(expected)
    assert det.result(-1).query == len(cli_loops) - 1
    with pytest.raises(IndexError):
        det.result(len(cli_loops))


def test_pose_of_a_loop_is_a_rotation(processed):
    det, _ = processed
    with_pose = [r for r in det.loops() if r.has_pose]
    assert with_pose
    for r in with_pose:
        R = r.rotation
        assert R.shape == (3, 3) and r.translation.shape == (3,)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
        assert np.linalg.det(R) == pytest.approx(1.0)
        assert np.linalg.norm(r.translation) == pytest.approx(1.0)
        # loops.csv's match_center is -R^T t.
        np.testing.assert_allclose(r.match_center, -R.T @ r.translation, atol=1e-12)


def test_process_features_gives_what_process_gives(demo_frames, processed):
    _, returned = processed
    det = loopdetect.Detector(config=SAMPLE_CONFIG)
    for (image, t), expected in zip(demo_frames, returned):
        keypoints, descriptors = loopdetect.extract_features(image, config=SAMPLE_CONFIG)
        assert keypoints.shape == (descriptors.shape[0], 6) and descriptors.dtype == np.uint8
        r = det.process_features(keypoints, descriptors, t)
        assert (r.status, r.match, r.inliers) == (expected.status, expected.match, expected.inliers)


def test_bgr_image_and_nx7_and_nx2_keypoints(demo_frames):
    det = loopdetect.Detector(config=SAMPLE_CONFIG)
    image, t = demo_frames[0]
    r = det.process(np.dstack([image] * 3), t)  # BGR with equal channels: the same grey image
    assert r.features == loopdetect.Detector(config=SAMPLE_CONFIG).process(image, t).features
    keypoints, descriptors = loopdetect.extract_features(demo_frames[1][0], config=SAMPLE_CONFIG)
    seven = np.hstack([keypoints, -np.ones((len(keypoints), 1), np.float32)])
    assert det.process_features(seven.astype(np.float64), descriptors, demo_frames[1][1]).features == len(keypoints)
    assert det.process_features(keypoints[:, :2], descriptors, demo_frames[2][1]).features == len(keypoints)
    assert len(det) == 3


def test_bad_images_raise_value_error(demo_frames):
    det = loopdetect.Detector(config=SAMPLE_CONFIG)
    image, t = demo_frames[0]
    with pytest.raises(ValueError, match="uint8, got float64"):
        det.process(image.astype(np.float64), t)
    with pytest.raises(ValueError, match=r"shape \(H, W\) grey or \(H, W, 3\) BGR, got \(150, 496, 4\)"):
        det.process(np.dstack([image] * 4), t)
    with pytest.raises(ValueError, match=r"got \(74400,\)"):
        det.process(image.ravel(), t)
    with pytest.raises(ValueError, match="numpy array"):
        det.process([[0, 1], [2, 3]], t)
    with pytest.raises(ValueError, match="empty"):
        det.process(np.zeros((0, 10), np.uint8), t)
    assert len(det) == 0  # nothing was processed
    det.process(image[:, ::2], t)  # a strided view is fine (copied)
    with pytest.raises(ValueError, match="[Tt]imestamp"):
        det.process(image, t - 1.0)


def test_bad_features_raise_value_error(demo_frames):
    det = loopdetect.Detector(config=SAMPLE_CONFIG)
    keypoints, descriptors = loopdetect.extract_features(demo_frames[0][0], config=SAMPLE_CONFIG)
    with pytest.raises(ValueError, match=r"shape \(N, 32\).*got \(\d+, 16\)"):
        det.process_features(keypoints, descriptors[:, :16], 0.0)
    with pytest.raises(ValueError, match="dtype uint8, got int64"):
        det.process_features(keypoints, descriptors.astype(np.int64), 0.0)
    with pytest.raises(ValueError, match=r"keypoints: expected shape .* got \(\d+, 3\)"):
        det.process_features(keypoints[:, :3], descriptors, 0.0)
    with pytest.raises(ValueError, match=r"\d+ keypoints but \d+ descriptors"):
        det.process_features(keypoints[1:], descriptors, 0.0)
    assert len(det) == 0


def test_config_errors_name_the_file_or_key(tmp_path):
    missing = str(tmp_path / "no_such_config.yaml")
    with pytest.raises(OSError, match="no_such_config.yaml"):
        loopdetect.Detector(config=missing)
    bad = tmp_path / "bad.yaml"
    bad.write_text("detector:\n  alpha: 0.3\n  no_such_key: 1\n")
    with pytest.raises(loopdetect.ConfigError, match="no_such_key") as e:
        loopdetect.Detector(config=str(bad), vocabulary=DEMO_VOCABULARY)
    assert isinstance(e.value, loopdetect.FormatError) and isinstance(e.value, ValueError)
    with pytest.raises(loopdetect.ConfigError, match="detector.alpha"):
        loopdetect.Detector(config=SAMPLE_CONFIG, set={"detector.alpha": "abc"})
    with pytest.raises(ValueError, match="vocabulary.file is empty"):
        loopdetect.Detector()  # the vocabulary tree needs a vocabulary
    loopdetect.Detector(set={"index.method": "hashbow"})  # HashBoW needs none


def test_bad_vocabulary_file_raises_format_error(tmp_path):
    corrupt = tmp_path / "corrupt.ldv"
    data = bytearray(open(DEMO_VOCABULARY, "rb").read())
    data[len(data) // 2] ^= 0xFF
    corrupt.write_bytes(bytes(data))
    with pytest.raises(loopdetect.FormatError, match="corrupt.ldv"):
        loopdetect.Vocabulary.load(str(corrupt))
    with pytest.raises(loopdetect.FormatError, match="corrupt.ldv"):
        loopdetect.Detector(config=SAMPLE_CONFIG, vocabulary=str(corrupt))
    with pytest.raises(OSError, match="missing.ldv"):
        loopdetect.Vocabulary.load(str(tmp_path / "missing.ldv"))


def test_save_and_load_continue_exactly(demo_frames, cli_loops, tmp_path):
    det = loopdetect.Detector(config=SAMPLE_CONFIG)
    half = len(demo_frames) // 2
    for image, t in demo_frames[:half]:
        det.process(image, t)
    path = str(tmp_path / "state.ldck")
    det.save(path)
    loaded = loopdetect.Detector.load(path, config=SAMPLE_CONFIG)
    assert len(loaded) == half
    for image, t in demo_frames[half:]:
        loaded.process(image, t)
    assert_same_as_csv(loaded.results(), cli_loops)
    rng = np.random.default_rng(0)
    other = loopdetect.Vocabulary.train([rng.integers(0, 256, (100, 32), dtype=np.uint8) for _ in range(3)], k=2, levels=4)
    with pytest.raises(loopdetect.FormatError, match="state.ldck"):
        loopdetect.Detector.load(path, config=SAMPLE_CONFIG, vocabulary=other)


def test_detector_with_a_vocabulary_object(demo_frames):
    vocabulary = loopdetect.Vocabulary.load(DEMO_VOCABULARY)
    det = loopdetect.Detector(config=SAMPLE_CONFIG, vocabulary=vocabulary)
    assert det.vocabulary.checksum == vocabulary.checksum
    assert det.intrinsics is not None and det.intrinsics[0] > 0  # from the dataset's calib.txt, as the CLI
    assert det.config_value("verification.min_inliers") == "50"
    det.process(demo_frames[0][0], demo_frames[0][1])
    assert len(det) == 1


def test_process_releases_the_gil():
    """Python code runs while process() works on a large image: held, the GIL would stop this
    thread for the whole call (one gap as long as the call between two loop iterations)."""
    import threading
    import time

    rng = np.random.default_rng(1)
    image = rng.integers(0, 256, (3000, 4000), dtype=np.uint8)  # ORB on 12 Mpx: a few hundred ms
    det = loopdetect.Detector(config=SAMPLE_CONFIG, set={"features.num_features": 5000})
    done = threading.Event()
    call_s = []

    def work():
        start = time.perf_counter()
        det.process(image, 0.0)
        call_s.append(time.perf_counter() - start)
        done.set()

    thread = threading.Thread(target=work)
    last = time.perf_counter()
    longest_gap = 0.0
    thread.start()
    while not done.is_set():
        now = time.perf_counter()
        longest_gap = max(longest_gap, now - last)
        last = now
    thread.join()
    assert len(det) == 1
    assert call_s[0] > 0.05, call_s  # long enough to tell
    assert longest_gap < call_s[0] / 2, (longest_gap, call_s[0])

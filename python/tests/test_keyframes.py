"""The keyframe calls: caller ids, add-only, query-only, against process_features on the same frames."""
import numpy as np
import pytest

import loopdetect
from conftest import SAMPLE_CONFIG


@pytest.fixture(scope="module")
def demo_features(demo_frames):
    return [(loopdetect.extract_features(image, config=SAMPLE_CONFIG), t) for image, t in demo_frames]


def test_keyframe_ids_name_query_and_match_and_query_changes_nothing(demo_features, tmp_path):
    plain = loopdetect.Detector(config=SAMPLE_CONFIG, set={"detector.confirm_window": 0})
    keyed = loopdetect.Detector(config=SAMPLE_CONFIG, set={"detector.confirm_window": 0})
    loops = 0
    for i, ((keypoints, descriptors), t) in enumerate(demo_features):
        expected = plain.process_features(keypoints, descriptors, t)
        if i % 5 == 0 and i > 0:
            entries = keyed.stats()["postings"]
            q = keyed.query(keypoints, descriptors, t)
            assert (q.status, q.match, q.inliers) == (expected.status, expected.match, expected.inliers), i
            assert q.query_id == -1 and len(keyed) == i and keyed.stats()["postings"] == entries
        r = keyed.process_keyframe(100 + 3 * i, keypoints, descriptors, t)
        assert r.query_id == 100 + 3 * i
        assert (r.status, r.match) == (expected.status, expected.match), i
        if r.status == "loop":
            loops += 1
            assert r.match_id == 100 + 3 * r.match
            assert keyed.frame_of_keyframe(r.match_id) == r.match
            if r.has_pose:
                c = r.pose_covariance
                assert c.shape == (5, 5)
                np.testing.assert_allclose(c, c.T, atol=1e-15)
                assert np.linalg.eigvalsh(c).min() > 0
        else:
            assert r.match_id == -1
    assert loops > 5
    assert keyed.keyframe_id(7) == 121 and keyed.frame_of_keyframe(5) == -1
    keyed.save(str(tmp_path / "k.ldck"))
    loaded = loopdetect.Detector.load(str(tmp_path / "k.ldck"), config=SAMPLE_CONFIG, set={"detector.confirm_window": 0})
    assert loaded.keyframe_id(7) == 121


def test_add_keyframe_and_bad_ids(demo_features):
    det = loopdetect.Detector(config=SAMPLE_CONFIG)
    (keypoints, descriptors), t = demo_features[0]
    det.add_keyframe(42, keypoints, descriptors, t)
    assert det.result(0).status == "not_queried" and det.keyframe_id(0) == 42
    with pytest.raises(ValueError, match="keyframe id 42 is already taken"):
        det.process_keyframe(42, keypoints, descriptors, t)
    with pytest.raises(ValueError, match="negative"):
        det.add_keyframe(-1, keypoints, descriptors, t)
    with pytest.raises(IndexError):
        det.keyframe_id(1)


def test_loading_with_other_options_is_refused(demo_features, tmp_path):
    det = loopdetect.Detector(config=SAMPLE_CONFIG)
    for (keypoints, descriptors), t in demo_features[:3]:
        det.process_features(keypoints, descriptors, t)
    det.save(str(tmp_path / "s.ldck"))
    with pytest.raises(loopdetect.FormatError, match="detector.alpha: saved 0.3, given 0.4"):
        loopdetect.Detector.load(str(tmp_path / "s.ldck"), config=SAMPLE_CONFIG, set={"detector.alpha": 0.4})

"""loopdetect.Vocabulary: load, train, save, transform."""
import numpy as np
import pytest

import loopdetect
from conftest import DEMO_VOCABULARY, SAMPLE_CONFIG


def test_load_demo_vocabulary():
    v = loopdetect.Vocabulary.load(DEMO_VOCABULARY)
    # config/sample.yaml: k=10, L=5
    assert (v.k, v.levels) == (10, 5)
    assert 0 < v.num_words <= 10 ** 5
    assert v.weighting == "tf-idf" and v.scoring == "l1"


def test_train_is_deterministic_and_round_trips(tmp_path, demo_frames):
    descriptors = [loopdetect.extract_features(image, config=SAMPLE_CONFIG)[1] for image, _ in demo_frames[:40:4]]
    # tf weighting: idf would zero the words every training image has.
    a = loopdetect.Vocabulary.train(descriptors, k=4, levels=2, weighting="tf", seed=3)
    b = loopdetect.Vocabulary.train(descriptors, k=4, levels=2, weighting="tf", seed=3, threads=1)
    assert a.checksum == b.checksum
    assert (a.k, a.levels) == (4, 2) and a.num_words == 16  # enough descriptors for every node
    path = str(tmp_path / "v.ldv")
    a.save(path)
    assert loopdetect.Vocabulary.load(path).checksum == a.checksum
    bow = a.transform(descriptors[0])
    assert set(bow) <= set(range(16))
    assert bow and sum(abs(w) for w in bow.values()) == pytest.approx(1.0)  # L1-normalised (scoring l1)
    assert a.score(bow, bow) == pytest.approx(1.0)
    assert 0.0 <= a.score(bow, a.transform(descriptors[-1])) < 1.0


def test_train_rejects_bad_options_and_descriptors():
    d = [np.zeros((5, 32), np.uint8)]
    with pytest.raises(ValueError, match="branching|k"):
        loopdetect.Vocabulary.train(d, k=1, levels=2)
    with pytest.raises(ValueError, match=r"\(N, 32\)"):
        loopdetect.Vocabulary.train([np.zeros((5, 31), np.uint8)], k=2, levels=1)
    with pytest.raises(ValueError, match="no_such"):
        loopdetect.Vocabulary.train(d, weighting="no_such")

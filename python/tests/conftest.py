"""Shared fixtures: the demo sequence and the CLI's own outputs on it (the oracle: the C++ tool)."""
import csv
import os
import pathlib
import subprocess

import numpy as np
import pytest
from PIL import Image

SOURCE_DIR = pathlib.Path(os.environ.get("LOOPDETECT_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
SAMPLE_CONFIG = str(SOURCE_DIR / "config" / "sample.yaml")
DEMO_SEQUENCE = SOURCE_DIR / "data" / "kitti_demo" / "sequences" / "00"
DEMO_VOCABULARY = str(SOURCE_DIR / "data" / "kitti_demo" / "vocabulary.ldv")


def cli_path():
    path = os.environ.get("LOOPDETECT_CLI")
    if not path or not os.path.exists(path):
        pytest.skip("LOOPDETECT_CLI (the built loopdetect tool) is not set: run the tests through ctest")
    return path


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="session")
def demo_frames():
    """(grey uint8 image, timestamp) of every demo frame, as the KITTI reader lists them."""
    times = [float(line) for line in (DEMO_SEQUENCE / "times.txt").read_text().split()]
    images = sorted((DEMO_SEQUENCE / "image_0").glob("*.png"))
    assert len(images) == len(times) == 413
    return [(np.array(Image.open(p)), t) for p, t in zip(images, times)]


@pytest.fixture(scope="session")
def cli_run(tmp_path_factory):
    """The CLI's `run` of config/sample.yaml: its output folder."""
    out = tmp_path_factory.mktemp("cli_run")
    subprocess.run([cli_path(), "run", "--config", SAMPLE_CONFIG, "--out", str(out)], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return out


@pytest.fixture(scope="session")
def cli_loops(cli_run):
    return read_csv(cli_run / "loops.csv")

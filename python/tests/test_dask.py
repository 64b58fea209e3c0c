"""loopdetect_dask.sweep and loopdetect_dask.benchmark on a local Dask cluster (2 worker processes)
against the CLI's own `loopdetect sweep` / `loopdetect benchmark` of the same grid (the oracle):
the same files, also when a worker dies mid-run; a bad setting or cell becomes an error row while
the others complete."""
import json
import os
import subprocess

import pytest

distributed = pytest.importorskip("distributed")

import loopdetect_dask  # noqa: E402  (after the skip: it imports distributed)
import loopdetect  # noqa: E402
from conftest import SAMPLE_CONFIG, SOURCE_DIR, cli_path, read_csv  # noqa: E402

GRID = {"detector.alpha": [0.1, 0.3], "verification.min_inliers": [25, 50]}
TIMEOUT_S = 90  # per sweep (the whole module takes ~30 s on 2 loaded cores)
# summary.json fields that legitimately differ: wall time, and the replay caches' counts (one
# cache per worker, so more verifications and fewer reuses than one shared cache).
VARYING = ("seconds", "verifications", "verifications_reused")


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None, timeout=60)
    c = distributed.Client(cluster, timeout=60)
    yield c
    c.close()
    cluster.close()


def cli_sweep(out, grid, cache):
    args = [cli_path(), "sweep", "--config", SAMPLE_CONFIG, "--cache", str(cache), "--out", str(out)]
    for key, values in grid.items():
        args += ["--param", f"{key}={','.join(str(v) for v in values)}"]
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return out


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    return cli_sweep(tmp_path_factory.mktemp("local"), GRID, tmp_path_factory.mktemp("local_cache"))


def assert_same_outputs(got, want):
    for name in ("pr.csv", "pr.png", "trajectory.png", "config.yaml"):
        assert (got / name).read_bytes() == (want / name).read_bytes(), name
    got_summary, want_summary = json.loads((got / "summary.json").read_text()), json.loads((want / "summary.json").read_text())
    assert set(got_summary) == set(want_summary)
    for key in want_summary:
        if key not in VARYING:
            assert got_summary[key] == want_summary[key], key
    # The same text but for the numbers that vary.
    strip = lambda text: [line for line in text.splitlines() if not any(f'"{k}"' in line for k in VARYING)]  # noqa: E731
    assert strip((got / "summary.json").read_text()) == strip((want / "summary.json").read_text())
    assert not (got / "errors.csv").exists()


def test_distributed_sweep_writes_the_local_sweeps_files(client, local, tmp_path):
    out = tmp_path / "dask"
    results = loopdetect_dask.sweep(client, config=SAMPLE_CONFIG, grid=GRID, out=str(out), cache=str(tmp_path / "cache"),
                                    timeout=TIMEOUT_S)
    assert len(results) == 1 and results[0]["errors"] == [] and results[0]["out"] == str(out)
    assert_same_outputs(out, local)
    rows = read_csv(local / "pr.csv")
    assert [p["tp"] for p in results[0]["points"]] == [int(r["tp"]) for r in rows]
    assert [p["setting"] for p in results[0]["points"]] == [
        f"detector.alpha={r['detector.alpha']} verification.min_inliers={r['verification.min_inliers']}" for r in rows]
    # Every worker that ran a setting verified in its own cache: at least the local sweep's count.
    assert results[0]["verifications"] >= json.loads((local / "summary.json").read_text())["verifications"]
    # The shared cache folder holds the features, extracted once (by the prepare task).
    assert len(list((tmp_path / "cache").glob("features_*"))) == 1


def test_a_worker_killed_mid_run_loses_only_its_task(client, local, tmp_path):
    marker = str(tmp_path / "killed_once")

    def kill_first_worker(setting):  # pickled by value (a local function): runs on the workers
        try:
            fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return
        os.close(fd)
        os._exit(1)  # the worker process dies in the middle of a setting task

    workers_before = set(client.scheduler_info()["workers"])
    out = tmp_path / "dask"
    results = loopdetect_dask.sweep(client, config=SAMPLE_CONFIG, grid=GRID, out=str(out), cache=str(tmp_path / "cache"),
                                    timeout=TIMEOUT_S, _task_hook=kill_first_worker)
    assert os.path.exists(marker), "no worker was killed"
    assert results[0]["errors"] == []
    assert_same_outputs(out, local)
    # The nanny replaced the dead worker (a new address), so one of the two is new.
    client.wait_for_workers(2, timeout=60)
    assert set(client.scheduler_info()["workers"]) != workers_before


def test_a_bad_setting_is_an_error_row_and_the_rest_completes(client, tmp_path):
    grid = {"detector.alpha": [0.1, 0.3], "verification.min_inliers": [25, 4, 50]}  # 4 < 8: refused
    out = tmp_path / "dask"
    results = loopdetect_dask.sweep(client, config=SAMPLE_CONFIG, grid=grid, out=str(out), cache=str(tmp_path / "cache"),
                                    timeout=TIMEOUT_S)
    errors = results[0]["errors"]
    assert [e["setting"] for e in errors] == ["detector.alpha=0.1 verification.min_inliers=4",
                                              "detector.alpha=0.3 verification.min_inliers=4"]
    assert all("min_inliers must be >= 8" in e["error"] and e["error"].startswith("ConfigError") for e in errors)
    assert read_csv(out / "errors.csv") == [
        {"detector.alpha": a, "verification.min_inliers": "4", "error": e["error"]} for a, e in zip(("0.1", "0.3"), errors)]
    # The other four settings: what the local sweep of them writes.
    good = cli_sweep(tmp_path / "local_good", GRID, tmp_path / "local_cache")
    assert results[0]["settings"] == 4
    assert (out / "pr.csv").read_bytes() == (good / "pr.csv").read_bytes()
    # A later sweep into the same folder without errors leaves no stale errors.csv.
    again = loopdetect_dask.sweep(client, config=SAMPLE_CONFIG, grid=GRID, out=str(out), cache=str(tmp_path / "cache"),
                                  timeout=TIMEOUT_S)
    assert again[0]["errors"] == [] and not (out / "errors.csv").exists()


def test_several_sequences_and_argument_errors(client, local, tmp_path):
    # The same sequence twice under two names: two folders, each the local sweep's files.
    results = loopdetect_dask.sweep(client, config=SAMPLE_CONFIG, grid=GRID, out=str(tmp_path / "dask"),
                                    sequences=[{"name": "a", "sequence": "00"}, {"name": "b", "sequence": "00"}],
                                    cache=str(tmp_path / "cache"), timeout=TIMEOUT_S)
    assert [r["name"] for r in results] == ["a", "b"]
    for name in ("a", "b"):
        assert (tmp_path / "dask" / name / "pr.csv").read_bytes() == (local / "pr.csv").read_bytes()
    with pytest.raises(ValueError, match="names must differ"):
        loopdetect_dask.sweep(client, config=SAMPLE_CONFIG, grid=GRID, out=str(tmp_path / "x"), sequences=["00", "00"])
    with pytest.raises(TimeoutError):  # the sweep's tasks are cancelled
        loopdetect_dask.sweep(client, config=SAMPLE_CONFIG, grid=GRID, out=str(tmp_path / "x"),
                              cache=str(tmp_path / "cache_timeout"), timeout=0.01)
    with pytest.raises(ValueError, match="only detector"):
        loopdetect_dask.sweep(client, config=SAMPLE_CONFIG, grid={"features.num_features": [500]}, out=str(tmp_path / "x"))


# --- benchmark ----------------------------------------------------------------------------------

# The two UKBench samples with ORB under the three methods, plus cells that cannot run: a dataset
# that cannot be read, a features type that is not implemented (unsupported rows) and an ONNX
# model file that does not exist (error rows). ~2 s on one core.
BENCHMARK_YAML = f"""datasets:
  - {{name: broken, type: oxford, images: no_images, gt: no_gt}}
  - {{name: ukbench56, type: groups, images: {SOURCE_DIR}/test/data/ukbench56, groups: {SOURCE_DIR}/test/data/ukbench56/groups.tsv}}
  - {{name: ukbench8, type: ukbench, images: {SOURCE_DIR}/test/data/ukbench, vocabulary: {{k: 8, levels: 3, seed: 1}}}}
methods: [vocabulary_tree, hashbow, hbst]
features:
  - {{type: orb, num_features: 500}}
  - {{type: surf}}
  - {{name: xfeat, type: onnx, model: missing.onnx}}
threads: 1
"""
# Columns (benchmark.csv) and cells (benchmark.md's tables) of wall times: the only ones that differ.
TIMING = ("add_ms", "query_ms", "extract_ms_per_image")


@pytest.fixture(scope="module")
def bench_config(tmp_path_factory):
    path = tmp_path_factory.mktemp("bench") / "bench.yaml"
    path.write_text(BENCHMARK_YAML)
    return str(path)


@pytest.fixture(scope="module")
def local_benchmark(bench_config, tmp_path_factory):
    out = tmp_path_factory.mktemp("local_benchmark")
    subprocess.run([cli_path(), "benchmark", "--config", bench_config, "--out", str(out)], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return out


def without_timing(folder):
    """benchmark.csv's rows without the timing columns, benchmark.md without its tables' last
    three cells (add ms, query ms, extract ms/image)."""
    text = (folder / "benchmark.csv").read_text()
    rows = [{k: v for k, v in r.items() if k not in TIMING} for r in read_csv(folder / "benchmark.csv")]
    md = []
    for line in (folder / "benchmark.md").read_text().splitlines():
        cells = line.split(" | ")
        md.append(" | ".join(cells[:-3]) if len(cells) == 12 else line)  # a dataset table's row (12 columns)
    return text.splitlines()[0], rows, md


def assert_same_benchmark(got, want):
    for name in ("recall_at_k.csv", "recall_at_k.png"):
        assert (got / name).read_bytes() == (want / name).read_bytes(), name
    assert without_timing(got) == without_timing(want)
    assert (got / "time_vs_accuracy.png").stat().st_size > 0


def test_distributed_benchmark_writes_the_local_benchmarks_files(client, bench_config, local_benchmark, tmp_path):
    out = tmp_path / "dask"
    rows = loopdetect_dask.benchmark(client, config=bench_config, out=str(out), timeout=TIMEOUT_S)
    assert_same_benchmark(out, local_benchmark)
    # The rows returned are benchmark.csv's (rounded there), in its order.
    want = read_csv(local_benchmark / "benchmark.csv")
    assert [(r["dataset"], r["features"], r["method"], r["status"]) for r in rows] == [
        (r["dataset"], r["features"], r["method"], r["status"]) for r in want]
    assert [f"{r['map']:.4f}" for r in rows if r["status"] == "ok"] == [r["map"] for r in want if r["status"] == "ok"]
    # The Python module's local benchmark is the CLI's too.
    local_rows = loopdetect.benchmark(config=bench_config, out=str(tmp_path / "python"))
    assert_same_benchmark(tmp_path / "python", local_benchmark)
    strip = lambda r: {k: v for k, v in r.items() if k not in TIMING}  # noqa: E731
    assert [strip(r) for r in local_rows] == [strip(r) for r in rows]


def test_bad_benchmark_cells_are_error_rows_and_the_rest_completes(client, bench_config, local_benchmark, tmp_path):
    def fail_ukbench8_orb(group):  # a task that raises (not bad input): retried, then its cells' error
        if group == (2, 0):
            raise RuntimeError("injected failure")

    rows = loopdetect_dask.benchmark(client, config=bench_config, out=str(tmp_path / "dask"), retries=0,
                                     timeout=TIMEOUT_S, _task_hook=fail_ukbench8_orb)
    assert len(rows) == 3 * 3 * 3
    by_cell = {(r["dataset"], r["features"], r["method"]): r for r in rows}
    for method in ("vocabulary_tree", "hashbow", "hbst"):
        for features in ("orb", "surf", "xfeat"):
            broken = by_cell[("broken", features, method)]
            assert broken["status"] == "error" and "no_images" in broken["error"], broken
        for dataset in ("ukbench56", "ukbench8"):
            assert by_cell[(dataset, "surf", method)]["status"] == "unsupported"
            xfeat = by_cell[(dataset, "xfeat", method)]
            assert xfeat["status"] == "error" and "missing.onnx: no such ONNX model file" in xfeat["error"], xfeat
        assert by_cell[("ukbench56", "orb", method)]["status"] == "ok"
        failed = by_cell[("ukbench8", "orb", method)]
        assert failed["status"] == "error" and failed["error"] == "RuntimeError: injected failure", failed
    # The cells that ran are the local run's; the failed group's rows are error rows in its place.
    got = {(r["dataset"], r["features"], r["method"]): r for r in read_csv(tmp_path / "dask" / "benchmark.csv")}
    for r in read_csv(local_benchmark / "benchmark.csv"):
        key = (r["dataset"], r["features"], r["method"])
        if key[:2] == ("ukbench8", "orb"):
            assert got[key]["status"] == "error" and got[key]["top1"] == ""
        else:
            assert {k: v for k, v in got[key].items() if k not in TIMING} == {k: v for k, v in r.items() if k not in TIMING}
    assert "| hbst | orb | ukbench8 | error | RuntimeError: injected failure |" in (tmp_path / "dask" / "benchmark.md").read_text()
    with pytest.raises(loopdetect.ConfigError, match="unknown"):  # a bad file fails before any task
        bad = tmp_path / "bad.yaml"
        bad.write_text(BENCHMARK_YAML.replace("methods: [", "methods: [nosuchmethod, "))
        loopdetect_dask.benchmark(client, config=str(bad), out=str(tmp_path / "x"))
    with pytest.raises(TimeoutError):  # the benchmark's tasks are cancelled
        loopdetect_dask.benchmark(client, config=bench_config, out=str(tmp_path / "x"), timeout=0.01)


def test_a_worker_killed_mid_benchmark_loses_only_its_task(client, bench_config, local_benchmark, tmp_path):
    marker = str(tmp_path / "killed_once")

    def kill_on_ukbench56(group):  # the group that does the most work
        if group != (1, 0):
            return
        try:
            fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return
        os.close(fd)
        os._exit(1)

    out = tmp_path / "dask"
    loopdetect_dask.benchmark(client, config=bench_config, out=str(out), timeout=TIMEOUT_S, _task_hook=kill_on_ukbench56)
    assert os.path.exists(marker), "no worker was killed"
    assert_same_benchmark(out, local_benchmark)
    client.wait_for_workers(2, timeout=60)

"""Distributed `loopdetect sweep` and `loopdetect benchmark` on Dask (distributed): a sweep's grid as
one task per (sequence, setting), a benchmark's as one task per (dataset, features) group.

    import distributed, loopdetect_dask
    client = distributed.Client("tcp://scheduler:8786")        # or distributed.LocalCluster(...)
    loopdetect_dask.sweep(client, config="/shared/loopdetect/config/sample.yaml",
                          grid={"detector.alpha": [0.1, 0.3], "verification.min_inliers": [25, 50]},
                          out="out/sweep", cache="/shared/cache")
    loopdetect_dask.benchmark(client, config="/shared/loopdetect/config/benchmark_demo.yaml", out="out/benchmark")

Sweep.

Why one task per setting (and not per chunk of settings): a setting's replay is the unit that
costs (seconds on a real sequence) and that a lost worker loses; the threshold-independent work
(features, vocabulary) is not repeated per task but kept per worker process: each worker builds
a sequence's loopdetect.SweepSequence once, on the first task of that sequence it runs, and every
later task of the sequence on that worker replays on it (sharing its replay cache of bags of words,
queries and verifications). SweepSequence objects cannot be pickled, so they never travel: the
tasks carry only the sequence's description and the setting, and return metrics dicts.

The `cache` folder is the local sweep's --cache (features and in-sequence vocabularies on disk):
here it is how workers share that work. One "prepare" task per sequence fills it first, then the
setting tasks of the other workers load it instead of extracting again. It must be one path that
every worker sees (a shared file system); so must the config and its dataset (paths are made
absolute on the client and passed as they are). `out` is written by the client only.

Failures: a task that raises an unexpected error is retried (`retries`); a worker that dies loses
only its running tasks, which the scheduler reschedules on other workers (its
`distributed.scheduler.allowed-failures`, default 3, bounds how often). Tasks are idempotent (the
same setting gives the same metrics anywhere; cache files are written atomically). A setting that
is bad input (a value the configuration refuses, a replay the sequence cannot do) is not retried:
it becomes an error row (the result's `errors`, and errors.csv in its folder) and the rest of the
grid completes. pr.csv, summary.json, pr.png, config.yaml and report.md are written by the local
sweep's own code (loopdetect._write_sweep_tables) from the settings that completed, so they are
the local sweep's bytes when all do, except summary.json's "seconds", "verifications" and
"verifications_reused" (wall time; the sums over the live workers' replay caches: each worker
verifies a pair once, so more than the local sweep's when settings spread over workers) and
report.md's time line. trajectory.png (and a vocabulary trained on the sequence) are drawn by a
last task on a worker, from the shown setting's replay, and copied into `out`.

Benchmark. Why one task per (dataset, features) group and not per cell (dataset x features x
method): a group's methods share its features, whose extraction (decoding and describing every
image, and the query regions) is most of a cell's cost, and the vocabulary trained on them; the
methods themselves (adding and querying the images) are cheap beside it. Features are large C++
arrays that do not pickle (and a cell-per-task split would have to ship them between workers or
extract them once per worker that runs a cell of the group), so the group is the unit that keeps
the threshold-independent work computed once without moving it: the task reads its dataset,
extracts, builds the vocabulary when a method needs it, and runs every method on them
(loopdetect._run_benchmark_group: the CLI's own code). The benchmark has no feature cache, so
nothing is shared between tasks but the dataset files (read again by each features entry of a
dataset: a listing and a ground-truth file, cheap beside the extraction). The parallelism is
datasets x features entries; a grid of one dataset and one features entry is one task.

The config (and the datasets, models and vocabulary files it names, relative to its folder) must
be at one path that every worker sees; `out` is written by the client. benchmark.csv,
benchmark.md, recall_at_k.csv and the two figures are written by the CLI's writer
(loopdetect._write_benchmark_tables) from the gathered rows in the CLI's order: recall_at_k.csv
and recall_at_k.png are the local run's bytes, benchmark.csv and benchmark.md are too but for the
timing columns (add_ms, query_ms, extract_ms_per_image; benchmark.md's add ms, query ms, extract
ms/image), and time_vs_accuracy.png plots the query time, so it differs. A cell that fails for
bad input (a dataset that cannot be read, a missing model file, a vocabulary that does not fit)
is an error row as in the local run, and a method that cannot take the features an unsupported
row; those are rows the task returns, not failures. A task that raises anyway (an unexpected
error, after its `retries`, or a worker killed more often than the scheduler's allowed-failures)
gives an error row per cell of its group with the exception's text; the other groups complete.
A worker that dies mid-task loses that group's task only: the scheduler runs it again elsewhere.
"""
import csv
import io
import os
import tempfile
import threading
import time

import distributed

import loopdetect

__all__ = ["sweep", "benchmark"]

_STORE_ATTRIBUTE = "_loopdetect_sweep_sequences"


def _absolute(path):
    return os.path.abspath(path) if path else ""


def _overrides(set_):
    """--set overrides as a sorted list of "key=value" strings (a dict, a string or a list)."""
    if set_ is None:
        return []
    if isinstance(set_, dict):
        return [f"{k}={('true' if v else 'false') if isinstance(v, bool) else v}" for k, v in set_.items()]
    if isinstance(set_, str):
        return [set_]
    return [str(x) for x in set_]


def _spec_key(spec):
    return repr(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in spec.items()))


def _worker_sequence(spec):
    """This worker's SweepSequence of `spec`, built on first use (one build per key, even with
    several threads per worker: the others wait for it)."""
    worker = distributed.get_worker()
    store = worker.__dict__.setdefault(_STORE_ATTRIBUTE, {"lock": threading.Lock(), "sequences": {}, "building": {}})
    key = _spec_key(spec)
    with store["lock"]:
        sequence = store["sequences"].get(key)
        if sequence is not None:
            return sequence
        build_lock = store["building"].setdefault(key, threading.Lock())
    with build_lock:
        with store["lock"]:
            sequence = store["sequences"].get(key)
        if sequence is None:
            sequence = loopdetect.SweepSequence(config=spec["config"], dataset_root=spec["dataset_root"],
                                                sequence=spec["sequence"], vocab=spec["vocab"], set=spec["set"],
                                                cache=spec["cache"])
            with store["lock"]:
                store["sequences"][key] = sequence
    return sequence


def _prepare_task(spec):
    """Builds the sequence on this worker (and fills the shared cache)."""
    return {"frames": len(_worker_sequence(spec)), "worker": distributed.get_worker().address}


# Errors of the input, the same on any worker: reported, not retried.
_INPUT_ERRORS = (ValueError, loopdetect.Error)


def _evaluate_task(spec, setting, prepared, hook):
    del prepared  # only a dependency: the sequence's cache is filled before the settings run
    if hook is not None:
        hook(setting)
    sequence = _worker_sequence(spec)
    try:
        metrics = sequence.evaluate(setting)
    except _INPUT_ERRORS as e:
        return {"error": f"{type(e).__name__}: {e}"}
    return {"metrics": metrics}


def _sequence_files_task(spec, setting, setting_text):
    """trajectory.png (and a trained vocabulary) of one setting, as {file name: bytes}."""
    sequence = _worker_sequence(spec)
    with tempfile.TemporaryDirectory(prefix="loopdetect_dask_") as folder:
        sequence._write_sequence_files(setting, setting_text, folder)
        files = {}
        for name in sorted(os.listdir(folder)):
            with open(os.path.join(folder, name), "rb") as f:
                files[name] = f.read()
        return files


def _stats_task(keys, dask_worker=None):
    """(verifications, reused) of this worker's replay caches, per sequence key (client.run)."""
    store = getattr(dask_worker, _STORE_ATTRIBUTE, None) if dask_worker is not None else None
    stats = {}
    if store is not None:
        with store["lock"]:
            for key in keys:
                sequence = store["sequences"].get(key)
                if sequence is not None:
                    s = sequence.replay_stats
                    stats[key] = (s["verifications"], s["reused"])
    return stats


def _sequence_specs(config, sequences, set_, cache):
    """[(name, spec)]: one per sequence; name None for the config's own sequence."""
    base = {"config": _absolute(config), "dataset_root": "", "sequence": "", "vocab": "", "set": _overrides(set_),
            "cache": _absolute(cache)}
    if sequences is None:
        return [(None, base)]
    specs = []
    for entry in sequences:
        spec = dict(base)
        if isinstance(entry, str):
            entry = {"sequence": entry}
        unknown = set(entry) - {"name", "dataset_root", "sequence", "vocab", "set"}
        if unknown:
            raise ValueError(f"sequences: unknown keys {sorted(unknown)} (name, dataset_root, sequence, vocab, set)")
        spec["dataset_root"] = _absolute(entry.get("dataset_root", ""))
        spec["sequence"] = str(entry.get("sequence", ""))
        spec["vocab"] = _absolute(entry.get("vocab", ""))
        spec["set"] = spec["set"] + _overrides(entry.get("set"))
        name = entry.get("name") or spec["sequence"] or os.path.basename(spec["dataset_root"].rstrip("/"))
        if not name:
            raise ValueError(f"sequences: {entry!r} needs a name (or a sequence / dataset_root)")
        specs.append((str(name), spec))
    names = [n for n, _ in specs]
    if len(set(names)) != len(names):
        raise ValueError(f"sequences: names must differ (their output folders), got {names}")
    return specs


def _error_text(exception):
    return f"{type(exception).__name__}: {exception}"


def _preferred_workers(keys, rows, workers):
    """Per setting, the worker it should rather run on (None: no preference): the settings sorted
    by their verification.* values, cut into one contiguous block per worker. A worker's replay
    cache answers a verification only if it made it with the same verification options, so
    settings that share them share verifications when they run on the same worker (the demo's
    12 alpha x 4 min_inliers grid on 2 workers: 31538 verifications spread anyhow, 18003 so, as
    many as the local sweep's). A hint only
    (allow_other_workers: idle workers still steal; results do not depend on where a task runs)."""
    if len(workers) < 2:
        return [None] * len(rows)
    group = [tuple(v for k, v in zip(keys, values) if k.startswith("verification.")) for values in rows]
    order = sorted(range(len(rows)), key=lambda i: (group[i], i))
    preferred = [None] * len(rows)
    for rank, i in enumerate(order):
        preferred[i] = workers[rank * len(workers) // len(rows)]
    return preferred


def sweep(client, config, grid, out, sequences=None, cache="", set=None, retries=2, timeout=None, locality=True,
          _task_hook=None):
    """`loopdetect sweep` of `grid` ({key: [values] or "start:stop:step"}, as loopdetect.sweep's
    params) over each sequence, on the Dask `client`'s workers.

    sequences: None (the config's own sequence, written into `out`) or a list of sequence ids
    (dataset.sequence) or dicts {name, dataset_root, sequence, vocab, set}, each written into
    out/<name>. cache: the shared feature / vocabulary cache folder (see the module's doc).
    set: overrides for every sequence. retries: Dask retries of a task that raised an unexpected
    error. timeout: seconds to wait for the grid (TimeoutError after). locality: steer settings
with the same verification.* values to the same worker (_preferred_workers). _task_hook: a callable run
    at the start of every setting task with its setting (tests use it to kill a worker).

    Returns one dict per sequence: loopdetect.sweep's (summary.json's numbers and `points`, the
    settings that completed), plus `errors` [{setting, values, error}] and `out`.
    """
    keys, rows = loopdetect._sweep_grid(grid)
    settings = [[f"{k}={v}" for k, v in zip(keys, values)] for values in rows]
    specs = _sequence_specs(config, sequences, set, cache)
    start = time.monotonic()

    workers = sorted(client.scheduler_info()["workers"]) if locality else []
    preferred = _preferred_workers(keys, rows, workers)
    # Every sequence's prepare task, then its settings: all submitted before anything is awaited.
    submitted = []
    for name, spec in specs:
        prepared = client.submit(_prepare_task, spec, retries=retries, pure=False)
        futures = [client.submit(_evaluate_task, spec, setting, prepared, _task_hook, retries=retries, pure=False,
                                 **({} if worker is None else {"workers": [worker], "allow_other_workers": True}))
                   for setting, worker in zip(settings, preferred)]
        submitted.append((name, spec, prepared, futures))

    deadline = None if timeout is None else start + timeout

    def wait(future):
        left = None if deadline is None else max(0.0, deadline - time.monotonic())
        return future.result(timeout=left)

    try:
        return _gather(client, keys, rows, settings, grid, out, submitted, wait, start, retries)
    except BaseException:
        # A timeout or an interrupt: nothing of this sweep keeps running on the cluster.
        client.cancel([f for _, _, prepared, futures in submitted for f in [prepared] + futures])
        raise


def _gather(client, keys, rows, settings, grid, out, submitted, wait, start, retries):
    """Waits for every setting task, writes each sequence's folder, returns sweep()'s list."""
    results = []
    for name, spec, prepared, futures in submitted:
        folder = out if name is None else os.path.join(out, name)
        gathered, errors, last_truth = [], [], ""
        for values, setting, future in zip(rows, settings, futures):
            try:
                answer = wait(future)
            except distributed.TimeoutError:
                raise
            except TimeoutError:
                raise
            except Exception as e:  # retries exhausted, a worker killed too often, a bad sequence
                answer = {"error": _error_text(e)}
            if "error" in answer:
                errors.append({"setting": " ".join(setting), "values": dict(zip(keys, values)), "error": answer["error"]})
            else:
                gathered.append((list(values), answer["metrics"]))
                last_truth = answer["metrics"]["ground_truth"]
        result = {"settings": 0, "points": []}
        if gathered:
            stats = client.run(_stats_task, [_spec_key(spec)])
            verifications = sum(s[_spec_key(spec)][0] for s in stats.values() if _spec_key(spec) in s)
            reused = sum(s[_spec_key(spec)][1] for s in stats.values() if _spec_key(spec) in s)
            seconds = time.monotonic() - start
            result = loopdetect._write_sweep_tables(config=spec["config"], params=grid, rows=gathered,
                                                    ground_truth=last_truth, seconds=seconds,
                                                    verifications=verifications, reused=reused, out=folder,
                                                    dataset_root=spec["dataset_root"], sequence=spec["sequence"],
                                                    vocab=spec["vocab"], set=spec["set"])
            shown_text = result["best_recall_at_full_precision_setting"] or result["best_f1_setting"]
            shown = next(i for i, (values, _) in enumerate(gathered)
                         if " ".join(f"{k}={v}" for k, v in zip(keys, values)) == shown_text)
            files = wait(client.submit(_sequence_files_task, spec,
                                       [f"{k}={v}" for k, v in zip(keys, gathered[shown][0])], shown_text,
                                       retries=retries, pure=False))
            for file_name, data in files.items():
                with open(os.path.join(folder, file_name), "wb") as f:
                    f.write(data)
        if errors:
            os.makedirs(folder, exist_ok=True)
            text = io.StringIO()
            writer = csv.writer(text, lineterminator="\n")
            writer.writerow(keys + ["error"])
            for e in errors:
                writer.writerow([e["values"][k] for k in keys] + [e["error"]])
            with open(os.path.join(folder, "errors.csv"), "w") as f:
                f.write(text.getvalue())
        elif os.path.exists(os.path.join(folder, "errors.csv")):
            os.remove(os.path.join(folder, "errors.csv"))  # an earlier sweep's into the same folder
        result["errors"] = errors
        result["out"] = folder
        if name is not None:
            result["name"] = name
        results.append(result)
    return results


def _benchmark_task(config, dataset, features, threads, hook):
    """The rows of one (dataset, features) group, as loopdetect.benchmark's dicts."""
    if hook is not None:
        hook((dataset, features))
    try:
        return {"rows": loopdetect._run_benchmark_group(config, dataset, features, -1 if threads is None else threads)}
    except _INPUT_ERRORS as e:  # the configuration itself (changed since the client read it): not retried
        return {"error": _error_text(e)}


def benchmark(client, config, out, threads=None, retries=2, timeout=None, _task_hook=None):
    """`loopdetect benchmark --config config --out out` on the Dask `client`'s workers: one task per
    (dataset, features) group (see the module's doc), the rows gathered in the CLI's order and
    written by its writer into `out`.

    threads: the extraction and training threads of each task (None: the configuration's
    `threads`, 0 = every core of the worker's machine; results do not depend on it). retries:
    Dask retries of a task that raised an unexpected error. timeout: seconds to wait for the grid
    (TimeoutError after; the tasks are cancelled). _task_hook: a callable run at the start of
    every task with its (dataset index, features index) (tests use it to kill a worker).

    Returns loopdetect.benchmark's list: one dict per cell (benchmark.csv's row, the scores
    unrounded, `status` "ok", "unsupported" or "error" with its `error`).
    """
    config = _absolute(config)
    groups = loopdetect._benchmark_groups(config)  # a bad file or method fails here, before any task
    os.makedirs(out, exist_ok=True)  # and so does an output folder that cannot be made
    start = time.monotonic()
    futures = [client.submit(_benchmark_task, config, g["dataset"], g["features"], threads, _task_hook, retries=retries, pure=False)
               for g in groups]
    deadline = None if timeout is None else start + timeout
    try:
        rows = []
        for group, future in zip(groups, futures):
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                answer = future.result(timeout=left)
            except (distributed.TimeoutError, TimeoutError):
                raise
            except Exception as e:  # retries exhausted, a worker killed too often
                answer = {"error": _error_text(e)}
            if "error" in answer:
                rows += [dict(cell, status="error", error=answer["error"]) for cell in group["cells"]]
            else:
                rows += answer["rows"]
    except BaseException:
        client.cancel(futures)
        raise
    loopdetect._write_benchmark_tables(rows, out)
    return rows

"""`previo batch` on a real local Ray instance (2 CPUs, started once for this module) and in the process
pool: a sweep equal to serial `previo run`s, failing tasks, killed workers, a resume after killing the
batch, the fallback when Ray is missing. Datasets: a few seconds of simulated feature tracks."""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import threading
import time

import previo
import pytest
import yaml
from previo.batch import load_spec, run_batch
from previo.batch.executors import POOL_NOTE
from previo.cli import main

try:
    import ray
except ImportError:  # a missing Ray is a broken test set-up, not a reason to skip
    pytest.fail("Ray is not installed: pip install .[test] installs it", pytrace=False)

# Files of a run directory that a deterministic run writes byte for byte (timing.csv holds timings).
SAME_FILES = ("trajectory.txt", "trajectory_causal.txt", "keyframes.txt", "states.csv", "frames.csv", "config.yaml",
              "log.txt")
SWEEP = {"datasets": [{"scenario": "euroc-like", "seeds": [0, 1], "duration": 4}],
         "grid": {"input.keyframe_every": [4, 6]}}


@pytest.fixture(scope="module")
def ray_cluster():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, object_store_memory=100 * 2**20)
    yield ray.get_runtime_context().gcs_address
    ray.shutdown()


def write_spec(path: pathlib.Path, spec: dict) -> pathlib.Path:
    path.write_text(yaml.safe_dump(spec))
    return path


def records(out) -> dict[str, dict]:
    return {p.parent.name: json.loads(p.read_text()) for p in pathlib.Path(out).glob("tasks/*/result.json")}


def run_json(run_dir, moved=("", "")) -> dict:
    d = json.loads((pathlib.Path(run_dir) / "run.json").read_text().replace(*moved))
    return {k: v for k, v in d.items() if k not in ("timing", "wall_s", "cpu_s")}


def assert_same_run(a, b, moved=("", "")):
    """Run directories a and b hold the same run; moved: (b's, a's) batch directory when the data moved."""
    a, b = pathlib.Path(a), pathlib.Path(b)
    old, new = (m.encode() for m in moved)
    for name in SAME_FILES:
        assert (a / name).read_bytes() == (b / name).read_bytes().replace(old, new), f"{a / name} differs from {b / name}"
    assert run_json(a) == run_json(b, moved)


@pytest.fixture(scope="module")
def ray_sweep(ray_cluster, tmp_path_factory):
    """The 4-task sweep (2 seeds x keyframe_every 4, 6) through `previo batch SPEC --out DIR` on Ray."""
    base = tmp_path_factory.mktemp("sweep")
    spec = write_spec(base / "sweep.yaml", SWEEP)
    assert main(["batch", str(spec), "--out", str(base / "ray"), "--quiet"]) == 0
    return spec, base / "ray"


@pytest.mark.slow
def test_sweep_on_ray_equals_serial_previo_runs(ray_sweep, tmp_path, capsys):
    out = ray_sweep[1]
    recs = records(out)
    assert sorted(recs) == sorted(f"euroc-like-d4-s{s}__input.keyframe_every={k}" for s in (0, 1) for k in (4, 6))
    for tid, rec in recs.items():
        assert rec["status"] == "ok" and rec["attempts"] == 1 and rec["error"] is None, rec
        assert rec["threads"] == {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
                                  "opencv": 1}
        seed, every = tid.split("-s")[1][0], int(tid.rsplit("=", 1)[1])
        data = out / "data" / f"euroc-like-d4-s{seed}"
        cfg = write_spec(tmp_path / f"c{every}.yaml", {"input": {"keyframe_every": every}})
        serial = tmp_path / tid
        assert main(["run", str(data), "--out", str(serial), "--config", str(cfg), "--quiet"]) == 0
        assert_same_run(out / "tasks" / tid / "run", serial)
        gt = str(data / "mav0" / "state_groundtruth_estimate0" / "data.csv")
        for name, file in (("final", "trajectory.txt"), ("online", "trajectory_causal.txt")):
            main(["eval", str(serial / file), gt, "--json", str(tmp_path / "e.json")])
            assert rec[name] == json.loads((tmp_path / "e.json").read_text()), (tid, name)
    # the sweep changed the runs: each setting its own keyframes and errors
    s0 = [recs[f"euroc-like-d4-s0__input.keyframe_every={k}"] for k in (4, 6)]
    assert s0[0]["run"]["keyframes"] > s0[1]["run"]["keyframes"]
    assert s0[0]["final"]["ate"]["rmse"] != s0[1]["final"]["ate"]["rmse"]
    assert all(r["final"]["ate"]["rmse"] < 0.05 and r["final"]["ate"]["n"] > 70 for r in recs.values())
    # the data is what `previo sim` writes
    assert main(["sim", "euroc-like", "--seed", "1", "--duration", "4", "--out", str(tmp_path / "sim"), "--quiet"]) == 0
    for f in (tmp_path / "sim").rglob("*"):
        if f.is_file():
            assert f.read_bytes() == (out / "data" / "euroc-like-d4-s1" / f.relative_to(tmp_path / "sim")).read_bytes()
    # one table (csv, json) and the report page
    lines = (out / "results.csv").read_text().splitlines()
    assert len(lines) == 5 and lines[0].startswith("id,dataset,group,seed,setting")
    table = json.loads((out / "results.json").read_text())
    assert {t["id"]: t["final"] for t in table["tasks"]} == {k: r["final"] for k, r in recs.items()}
    capsys.readouterr()
    assert main(["report", str(out)]) == 0
    page = (out / "report.html").read_text()
    assert "report.html" in capsys.readouterr().out
    assert page.count("data:image/png;base64") == 2 and all(tid in page for tid in recs)
    assert main(["report", str(out / "tasks" / next(iter(recs)) / "run")]) == 0  # a task's run: a run report


def test_rerun_skips_finished_tasks(ray_sweep, capsys):
    spec, out = ray_sweep
    before = {p: p.read_bytes() for p in out.glob("tasks/*/*.json")}
    capsys.readouterr()
    assert main(["batch", str(spec), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "4 of 4 tasks finished before (same key): skipped" in err and "task(s) on" not in err
    assert {p: p.read_bytes() for p in out.glob("tasks/*/*.json")} == before


@pytest.mark.slow
def test_failing_tasks_are_recorded_and_the_others_go_on(ray_cluster, tmp_path):
    assert main(["sim", "euroc-like", "--duration", "3", "--out", str(tmp_path / "bad"), "--quiet"]) == 0
    imu = tmp_path / "bad" / "mav0" / "imu0" / "data.csv"
    lines = imu.read_text().splitlines()
    lines[5] = lines[5].split(",")[0] + ",abc,0,0,0,0,0"
    imu.write_text("\n".join(lines) + "\n")
    assert main(["sim", "euroc-like", "--duration", "3", "--out", str(tmp_path / "nogt"), "--quiet"]) == 0
    shutil.rmtree(tmp_path / "nogt" / "mav0" / "state_groundtruth_estimate0")
    spec = write_spec(tmp_path / "s.yaml", {"datasets": [str(tmp_path / "missing"), str(tmp_path / "bad"),
                                                         {"scenario": "euroc-like", "duration": 3},
                                                         str(tmp_path / "nogt")]})
    out = tmp_path / "out"
    assert main(["batch", str(spec), "--out", str(out), "--quiet"]) == 1  # failures: exit status 1
    recs = records(out)
    nogt = recs["nogt__defaults"]  # runs, with nothing to evaluate against
    assert nogt["status"] == "ok" and nogt["final"] is None and nogt["online"] is None and nogt["run"]["keyframes"] > 5
    missing, bad, good = (recs[f"{n}__defaults"] for n in ("missing", "bad", "euroc-like-d3-s0"))
    assert missing["status"] == "failed" and "not found" in missing["error"] and str(tmp_path / "missing") in missing["error"]
    assert bad["status"] == "failed" and "imu0/data.csv:6: field" in bad["error"], bad["error"]
    assert "Traceback" in bad["traceback"]
    assert good["status"] == "ok" and good["final"]["ate"]["rmse"] < 0.05
    csv = (out / "results.csv").read_text()
    assert csv.count(",failed,") == 2 and csv.count(",ok,") == 2


def kill_attempts(out: pathlib.Path, plan: dict[str, int], stop: threading.Event):
    """Kills the worker of each attempt of task t up to plan[t] attempts (SIGKILL, as the OOM killer would)."""
    killed = dict.fromkeys(plan, 0)
    while not stop.is_set():
        for tid, n in plan.items():
            try:
                attempts = json.loads((out / "tasks" / tid / "started.json").read_text())
            except (FileNotFoundError, ValueError):
                continue
            if killed[tid] < min(n, len(attempts)):
                os.kill(attempts[killed[tid]]["pid"], signal.SIGKILL)
                killed[tid] += 1
        time.sleep(0.01)
    return killed


@pytest.mark.slow
@pytest.mark.parametrize("executor", ["ray", "pool"])
def test_killed_worker_is_retried_once_then_failed(ray_cluster, tmp_path, executor):
    spec = load_spec(write_spec(tmp_path / "s.yaml", {"datasets": [{"scenario": "euroc-like", "duration": 6}],
                                                      "grid": {"input.keyframe_every": [4, 5, 6]}}))
    out = tmp_path / "out"
    plan = {"euroc-like-d6-s0__input.keyframe_every=4": 1, "euroc-like-d6-s0__input.keyframe_every=5": 2}
    stop = threading.Event()
    watcher = threading.Thread(target=kill_attempts, args=(out, plan, stop))
    watcher.start()
    try:
        counts = run_batch(spec, out, executor=executor, workers=2, progress=False, say=lambda s: None)
    finally:
        stop.set()
        watcher.join()
    recs = records(out)
    once, twice, untouched = (recs[f"euroc-like-d6-s0__input.keyframe_every={k}"] for k in (4, 5, 6))
    assert once["status"] == "ok" and once["attempts"] == 2
    assert twice["status"] == "failed" and "worker died twice" in twice["error"]
    assert untouched["status"] == "ok" and untouched["attempts"] == 1
    assert counts["ok"] == 2 and counts["failed"] == 1
    # the retried run is the same as a run never interrupted
    assert_same_run(out / "tasks" / "euroc-like-d6-s0__input.keyframe_every=4" / "run",
                    _serial(out / "data" / "euroc-like-d6-s0", {"input": {"keyframe_every": 4}}, tmp_path))


def _serial(data, config: dict, tmp_path) -> pathlib.Path:
    cfg = write_spec(tmp_path / "serial.yaml", config)
    assert main(["run", str(data), "--out", str(tmp_path / "serial"), "--config", str(cfg), "--quiet"]) == 0
    return tmp_path / "serial"


@pytest.mark.slow
def test_resume_after_killing_the_batch(ray_cluster, tmp_path):
    spec = write_spec(tmp_path / "s.yaml", {"datasets": [{"scenario": "euroc-like", "duration": 4}],
                                            "grid": {"backend.pixel_sigma": [0.4, 0.5, 0.6, 0.7, 0.8, 0.9]}})
    out = tmp_path / "out"
    here = str(pathlib.Path(previo.__file__).parents[1])  # the previo this test imports, installed or not
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([here, os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from previo.cli import main; sys.exit(main())",
                             "batch", str(spec), "--out", str(out), "--address", ray_cluster, "--quiet"], env=env)
    try:
        deadline = time.time() + 120
        while len(records(out)) < 2 and proc.poll() is None and time.time() < deadline:
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)  # no clean-up at all
    finally:
        proc.wait()
    done_before = records(out)
    assert 2 <= len(done_before) < 6, "the batch was to be killed with tasks left"
    unfinished = [p for p in out.glob("tasks/*/started.json") if p.parent.name not in done_before]
    pids = [a["pid"] for p in unfinished for a in json.loads(p.read_text())]
    deadline = time.time() + 60  # Ray ends the dead driver's tasks
    while any(_alive(pid) for pid in pids) and time.time() < deadline:
        time.sleep(0.1)
    assert main(["report", str(out)]) == 0  # an interrupted batch: its table and page say what is missing
    assert (out / "results.csv").read_text().count(",not run,") == 6 - len(done_before)
    kept = {t: (out / "tasks" / t / "result.json").read_bytes() for t in done_before}
    counts = run_batch(load_spec(spec), out, progress=False, say=lambda s: None)
    assert counts["skipped"] == len(done_before) and counts["ok"] == 6 - len(done_before) and counts["failed"] == 0
    assert {t: (out / "tasks" / t / "result.json").read_bytes() for t in done_before} == kept
    recs = records(out)
    assert len(recs) == 6 and all(r["status"] == "ok" and r["attempts"] == 1 for r in recs.values())
    assert_same_run(out / "tasks" / "euroc-like-d4-s0__backend.pixel_sigma=0.9" / "run",
                    _serial(out / "data" / "euroc-like-d4-s0", {"backend": {"pixel_sigma": 0.9}}, tmp_path))


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.slow
def test_process_pool_fallback_gives_the_same_results(ray_sweep, tmp_path, monkeypatch, capsys):
    spec, ray_out = ray_sweep
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError: as if not installed
    out = tmp_path / "pool"
    assert main(["batch", str(spec), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert err.count(POOL_NOTE) == 1 and "task(s) on local process pool (2 workers)" in err
    recs, ray_recs = records(out), records(ray_out)
    assert sorted(recs) == sorted(ray_recs)
    for tid, rec in recs.items():
        assert rec["status"] == "ok"
        assert {k: rec[k] for k in ("final", "online", "key")} == {k: ray_recs[tid][k] for k in ("final", "online", "key")}
        assert_same_run(out / "tasks" / tid / "run", ray_out / "tasks" / tid / "run", (str(ray_out), str(out)))
    with pytest.raises(RuntimeError, match="Ray is not installed"):
        run_batch(load_spec(spec), tmp_path / "ray", executor="ray", progress=False)


def test_progress_bar_counts_done_failed_and_time_left(ray_cluster, tmp_path, capsys):
    spec = load_spec(write_spec(tmp_path / "s.yaml", {"datasets": [str(tmp_path / f"gone{i}") for i in range(3)]}))
    counts = run_batch(spec, tmp_path / "out", progress=True)
    err = capsys.readouterr().err
    assert counts["failed"] == 3
    assert "previo batch: 0/3 done" in err and "previo batch: 3/3 done, 3 failed" in err and " left" in err
    assert err.count("FileNotFoundError: dataset") == 3  # each failure also as a line above the bar

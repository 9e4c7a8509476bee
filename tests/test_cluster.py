"""Trials on a cluster through joblib's backends: a run on local Ray and Dask clusters (two
workers each) records exactly what joblib's own worker processes record, and a worker that dies
mid-stage loses nothing on any backend."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
#: The tiny curriculum's first stages, up to its first trial stage (which runs on the workers).
PREFIX = ("babble", "observe_bumps", "focused_babble", "measure_jacobians", "reach_random")


def _descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                ppid = int((p / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(p.name))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def _simulating_worker(pid: int) -> bool:
    """A worker process of loky, Ray or Dask that has built a simulated world (SAPIEN loaded)."""
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ")
        return (any(k in cmd for k in (b"loky", b"ray::PoolActor", b"spawn_main")) and
                b"sapien" in Path(f"/proc/{pid}/maps").read_bytes())
    except OSError:
        return False


def _run_killing_a_worker(cmd: list[str], records: Path, timeout: float = 900):
    """Run ``cmd``; as soon as a worker is simulating while ``records`` is being written, SIGKILL
    it.  The finished process, and whether a worker was killed."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    killed = False
    deadline = time.monotonic() + timeout
    while proc.poll() is None and not killed and time.monotonic() < deadline:
        if records.exists() and records.read_bytes().count(b"\n") < 6:
            workers = [p for p in _descendants(proc.pid) if _simulating_worker(p)]
            if workers:
                os.kill(workers[0], signal.SIGKILL)
                killed = True
        time.sleep(0.1)
    out, err = proc.communicate(timeout=timeout)
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err), killed


@pytest.mark.slow
@pytest.mark.parametrize("backend, module", [("processes", "joblib"), ("ray", "ray"), ("dask", "distributed")])
def test_a_worker_killed_mid_stage_loses_nothing_on_any_backend(tiny_run, tmp_path, backend, module):
    """The first stages of the tiny curriculum on two workers (joblib's processes, a local Ray or
    Dask cluster); one worker is killed (SIGKILL) while observe_bumps runs on them.  Either the
    backend runs the lost trajectories again and the run completes, or the run stops with one line
    saying to resume, and the same command completes it.  Either way the records are the session's
    tiny run's (the processes backend, undisturbed), byte for byte."""
    pytest.importorskip(module)
    run = tmp_path / "run"
    cmd = [str(BIN / "pps-run"), f"hydra.run.dir={run}", "curriculum=tiny", f"curriculum.order=[{','.join(PREFIX)}]",
           "parallel.workers=2", f"parallel.backend={backend}"]
    out, killed = _run_killing_a_worker(cmd, run / "records" / "observe_bumps.jsonl")
    assert killed, "no worker was seen simulating during observe_bumps"
    if out.returncode != 0:
        assert out.returncode == 1, out.stderr[-3000:]
        said = [line for line in out.stderr.splitlines() if line.startswith("pps-run:")]
        assert len(said) == 1 and "a worker died during observe_bumps" in said[0] and \
            "run the same command again to resume" in said[0], out.stderr[-3000:]
        assert "Traceback" not in out.stderr, out.stderr[-3000:]
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    for name in PREFIX:
        assert (run / "records" / f"{name}.jsonl").read_bytes() == \
            (tiny_run / "records" / f"{name}.jsonl").read_bytes(), name


def test_a_bad_backend_or_a_stray_address_is_refused_before_work(tmp_path):
    for override, message in (("parallel.backend=spark", "parallel.backend = 'spark'; allowed: processes, ray, dask"),
                              ("parallel.address=tcp://x:8786", "needs parallel.backend ray or dask")):
        out = subprocess.run([str(BIN / "pps-run"), "--validate", f"hydra.run.dir={tmp_path}", override],
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 2 and message in out.stderr, out.stderr[-2000:]
        assert not (tmp_path / "run.json").exists()

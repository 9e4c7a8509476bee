"""Trials on a cluster through joblib's backends: a run on local Ray and Dask clusters (two
workers each) records exactly what joblib's own worker processes record."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
#: The tiny curriculum's first stages, up to its first trial stage (which runs on the workers).
PREFIX = ("babble", "observe_bumps", "focused_babble", "measure_jacobians", "reach_random")


@pytest.mark.slow
@pytest.mark.parametrize("backend, module", [("ray", "ray"), ("dask", "distributed")])
def test_a_cluster_backend_records_what_the_processes_backend_records(tiny_run, tmp_path, backend, module):
    """The first stages of the tiny curriculum on a local cluster of two workers: their records
    are the session's tiny run's (joblib's own processes, two workers), byte for byte."""
    pytest.importorskip(module)
    run = tmp_path / "run"
    out = subprocess.run([str(BIN / "pps-run"), f"hydra.run.dir={run}", "curriculum=tiny",
                          f"curriculum.order=[{','.join(PREFIX)}]", "parallel.workers=2",
                          f"parallel.backend={backend}"], capture_output=True, text=True, timeout=900)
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

"""Trials on a cluster through joblib's backends: a run on local Ray and Dask clusters (two
workers each) records exactly what joblib's own worker processes record."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
#: The tiny curriculum up to its first two trial stages (the stages that run on the workers).
SHORT = ["curriculum=tiny", "curriculum.order=[babble,observe_bumps,reach_random,learn_intersection,"
         "reach_candidates]", "parallel.workers=2"]


def _run(run_dir: Path, *overrides: str) -> Path:
    out = subprocess.run([str(BIN / "pps-run"), f"hydra.run.dir={run_dir}", *SHORT, *overrides],
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    return run_dir


@pytest.fixture(scope="module")
def on_processes(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("processes") / "run")


@pytest.mark.slow
@pytest.mark.parametrize("backend, module", [("ray", "ray"), ("dask", "distributed")])
def test_a_cluster_backend_records_what_the_processes_backend_records(on_processes, tmp_path, backend, module):
    pytest.importorskip(module)
    run = _run(tmp_path / "run", f"parallel.backend={backend}")
    names = sorted(p.name for p in (on_processes / "records").glob("*.jsonl"))
    assert names == sorted(p.name for p in (run / "records").glob("*.jsonl"))
    for name in names:
        assert (run / "records" / name).read_bytes() == (on_processes / "records" / name).read_bytes(), name


def test_a_bad_backend_or_a_stray_address_is_refused_before_work(tmp_path):
    for override, message in (("parallel.backend=spark", "parallel.backend = 'spark'; allowed: processes, ray, dask"),
                              ("parallel.address=tcp://x:8786", "needs parallel.backend ray or dask")):
        out = subprocess.run([str(BIN / "pps-run"), "--validate", f"hydra.run.dir={tmp_path}", override],
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 2 and message in out.stderr, out.stderr[-2000:]
        assert not (tmp_path / "run.json").exists()

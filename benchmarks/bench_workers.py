"""Trials per second with 1, 2, ... workers (issue 19): one finished stage of a run re-run in a
scratch copy of the run directory with ``parallel.workers=K`` (and a backend), timed from the
stage's own ``seconds``, which include the workers' start-up (each builds the world once).

Usage: ``.venv/bin/python benchmarks/bench_workers.py RUN_DIR [STAGE] [--trials N]
[--workers 1,2,4] [--backend processes|ray|dask] [OVERRIDE ...]``; RUN_DIR is a run of the
default configuration (or give the overrides it was made with).  More workers than cores
simulates a bigger machine's scheduling only; the figure then shows the cost of sharing the
cores.  Prints figures; asserts nothing.
"""
from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

BIN = Path(sys.executable).parent


def scratch_copy(run_dir: Path, stage: str, into: Path) -> list[str]:
    """``run_dir`` copied to ``into`` without ``stage`` and what follows it; returns the stage
    order up to ``stage``."""
    started = json.loads((run_dir / "run.json").read_text())
    cur = started["config"]["curriculum"]
    names = list(cur.get("order") or cur["stages"])
    if stage not in names:
        raise SystemExit(f"no stage {stage!r} in {run_dir}; it has: {', '.join(names)}")
    shutil.copytree(run_dir, into, ignore=shutil.ignore_patterns("frames", "figures"))
    for later in names[names.index(stage):]:
        (into / "records" / f"{later}.jsonl").unlink(missing_ok=True)
        (into / "checkpoints" / f"{later}.json").unlink(missing_ok=True)
    (into / "summary.json").unlink(missing_ok=True)
    return names[:names.index(stage) + 1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("stage", nargs="?", default="reach_test")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--backend", default="processes")
    args, overrides = ap.parse_known_args()
    for k in [int(x) for x in args.workers.split(",")]:
        with tempfile.TemporaryDirectory() as tmp:
            scratch = Path(tmp) / "run"
            order = scratch_copy(args.run_dir, args.stage, scratch)
            out = subprocess.run([str(BIN / "pps-run"), f"hydra.run.dir={scratch}", f"curriculum.order=[{','.join(order)}]",
                                  f"curriculum.stages.{args.stage}.params.trials={args.trials}",
                                  f"parallel.workers={k}", f"parallel.backend={args.backend}", *overrides],
                                 capture_output=True, text=True)
            if out.returncode != 0:
                raise SystemExit(out.stderr[-2000:])
            secs = json.loads((scratch / "summary.json").read_text())["stages"][args.stage]["seconds"]
        print(f"[{args.stage} on {args.backend}] {k} worker(s): {args.trials} trials in {secs:.1f} s = "
              f"{args.trials / secs:.2f} trials/s")


if __name__ == "__main__":
    main()

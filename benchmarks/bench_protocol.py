"""Wall time of whole protocols: ``pps-run curriculum=quick`` and (with --paper) the default.

Goals (issue 5): quick <= 3 minutes, the default protocol <= 20 minutes on a 2-core machine.
Prints each stage's seconds and the total; asserts nothing.
Usage: ``.venv/bin/python benchmarks/bench_protocol.py [--paper] [OVERRIDE ...]``, e.g.
``parallel.workers=1`` for the one-process time.
"""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BIN = Path(sys.executable).parent


def run(curriculum: str, overrides: list[str]) -> None:
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        subprocess.run([str(BIN / "pps-run"), f"hydra.run.dir={d}", f"curriculum={curriculum}", *overrides],
                       check=True, capture_output=True, text=True)
        total = time.perf_counter() - t
        stages = json.loads((Path(d) / "summary.json").read_text())["stages"]
    print(f"[{curriculum} {' '.join(overrides)}] total {total:.0f} s ({total / 60:.1f} min) including start-up")
    for name, s in stages.items():
        print(f"    {name:<20} {s.get('seconds', 0):>7.1f} s")


if __name__ == "__main__":
    extra = [a for a in sys.argv[1:] if "=" in a]
    run("quick", extra)
    if "--paper" in sys.argv:
        run("paper", extra)

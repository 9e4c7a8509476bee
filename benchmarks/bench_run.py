"""Where a finished run's time went, stage by stage, beside the physical floor of its work on
this machine (issue 38).

Each stage's checkpoint holds what its work cost (``cost``, written by the curriculum): its wall
seconds and worker count, the seconds the run's world took to build, and the body's counts and
seconds in the run's process and its worker processes: frames rendered and frames given again
from the picture cache, seconds rendering, physics steps and their seconds, and each new
process's first picture (its renderer's set-up: pipelines, and before commit 4ed0770 SAPIEN's
BRDF lookup table, 4 s on lavapipe).  This prints them per stage and in all, with
the Python remainder (the stage's core-seconds less what the body accounts for: behaviour trees,
graph queries, perception, records), and how many trials of the stages whose trials learn from
each other were run again (``trials_run_again``: begun side by side before an example that
changed them).

The floor: the run's frames rendered at the still-scene render time of this machine, its physics
steps at the seconds the engine took for them (contacts cost what they cost), and one first
picture per process the run needs (one, and one per worker), spread perfectly over this
machine's cores.  The ratio of the run's wall time to it says how far the run is from the work
it cannot avoid; the figures beside it say where the difference goes.

Usage: ``.venv/bin/python benchmarks/bench_run.py RUN_DIR``.  Prints figures; asserts nothing.
Runs made before the checkpoints held ``cost`` show only their stages' seconds.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

KEYS = ("frames_rendered", "frames_reused", "render_s", "physics_steps", "physics_s", "processes", "first_frame_s")


def stage_costs(run_dir: Path) -> list[tuple[str, dict]]:
    """(stage, its checkpoint's cost) in the run's order, for every finished stage."""
    from omegaconf import OmegaConf

    from ppsframework.config import stage_specs

    started = json.loads((run_dir / "run.json").read_text())
    out = []
    for spec in stage_specs(OmegaConf.create(started["config"]).curriculum):
        path = run_dir / "checkpoints" / f"{spec['name']}.json"
        if path.exists():
            ckpt = json.loads(path.read_text())
            out.append((spec["name"], ckpt.get("cost") or {"wall_s": ckpt["summary"].get("seconds", 0.0)}))
    return out


def totals(cost: dict) -> dict:
    """The body's counts and seconds of one stage, the run's process and its workers together."""
    both = {k: 0.0 for k in KEYS}
    for part in (cost.get("main") or {}, cost.get("workers_cost") or {}):
        for k in KEYS:
            both[k] += float(part.get(k, 0.0))
    return both


def floors(run_dir: Path) -> tuple[float, float]:
    """This machine's still-scene render (s per frame) and first picture (s), measured on
    the run's own body and scene."""
    from omegaconf import OmegaConf

    from ppsframework.world import build_world

    cfg = OmegaConf.create(json.loads((run_dir / "run.json").read_text())["config"])
    t = time.perf_counter()
    world = build_world(cfg)
    body = world.body
    compile_s = float((getattr(body, "cost", {}) or {}).get("first_frame_s", time.perf_counter() - t))
    frames = []
    for _ in range(30):
        if hasattr(body, "forget_pictures"):
            body.forget_pictures()
        t = time.perf_counter()
        body.senses()
        frames.append(time.perf_counter() - t)
    body.close()
    return float(np.percentile(frames, 10)), compile_s


def main() -> None:
    usage = __doc__.split("Usage: ")[1].split("\n")[0]
    if len(sys.argv) != 2 or sys.argv[1] in ("-h", "--help"):
        sys.exit(usage)
    run_dir = Path(sys.argv[1])
    if not (run_dir / "run.json").is_file():
        sys.exit(f"{run_dir}: not a run directory (it has no run.json); {usage}")
    costs = stage_costs(run_dir)
    if not costs:
        sys.exit(f"{run_dir}: no finished stage")
    cores = os.cpu_count() or 1
    print(f"run {run_dir}: {len(costs)} finished stages; this machine: {cores} cores")
    print(f"{'stage':<24} {'wall s':>8} {'frames':>7} {'reused':>7} {'hit':>5} {'ms/frame':>8} "
          f"{'steps':>8} {'ms/step':>7} {'1st pic s':>9} {'python s':>9}")
    run = {k: 0.0 for k in KEYS}
    wall = built = remainder = 0.0
    workers_seen = 1
    for name, cost in costs:
        t = totals(cost)
        w = float(cost.get("wall_s", 0.0))
        parallel = bool(cost.get("workers_cost"))
        lanes = min(int(cost.get("workers", 1)), cores) if parallel else 1
        workers_seen = max(workers_seen, int(cost.get("workers", 1)) if parallel else 1)
        # the run's own first picture was taken building the world, before the stage's wall time
        own_compile = float((cost.get("main") or {}).get("first_frame_s", 0.0))
        accounted = t["render_s"] + t["physics_s"] + t["first_frame_s"] - own_compile
        python = max(0.0, w * lanes - accounted) if "main" in cost else float("nan")
        seen = t["frames_rendered"] + t["frames_reused"]
        print(f"{name:<24} {w:>8.1f} {t['frames_rendered']:>7.0f} {t['frames_reused']:>7.0f} "
              f"{(t['frames_reused'] / seen if seen else 0):>5.0%} "
              f"{(1e3 * t['render_s'] / t['frames_rendered'] if t['frames_rendered'] else 0):>8.1f} "
              f"{t['physics_steps']:>8.0f} {(1e3 * t['physics_s'] / t['physics_steps'] if t['physics_steps'] else 0):>7.3f} "
              f"{t['first_frame_s']:>9.1f} {python:>9.1f}")
        for k in KEYS:
            run[k] += t[k]
        wall += w
        built += float(cost.get("built_s", 0.0))
        remainder += 0.0 if python != python else python
    seen = run["frames_rendered"] + run["frames_reused"]
    print(f"\nin all: {wall + built:.0f} s wall ({built:.1f} s building the world)")
    print(f"  frames: {run['frames_rendered']:.0f} rendered, {run['frames_reused']:.0f} from the picture cache "
          f"(hit rate {run['frames_reused'] / seen if seen else 0:.0%}); "
          f"{1e3 * run['render_s'] / max(run['frames_rendered'], 1):.1f} ms per rendered frame, "
          f"{run['render_s']:.0f} s in all")
    print(f"  physics: {run['physics_steps']:.0f} steps, {1e3 * run['physics_s'] / max(run['physics_steps'], 1):.3f} "
          f"ms per step, {run['physics_s']:.0f} s in all")
    print(f"  first pictures: {run['processes']:.0f} processes, "
          f"{run['first_frame_s'] / max(run['processes'], 1):.1f} s each, {run['first_frame_s']:.0f} s in all")
    print(f"  Python remainder (core-seconds not rendering, stepping or setting up): {remainder:.0f} s")
    again = {name: int((cost.get("workers_cost") or {}).get("trials_run_again", 0)) for name, cost in costs}
    if any(again.values()):
        print(f"  trials run again (side by side, begun before an example that changed them): {sum(again.values())} "
              f"({', '.join(f'{k} {v}' for k, v in again.items() if v)})")
    frame, compile_s = floors(run_dir)
    need = 1 + (workers_seen if workers_seen > 1 else 0)
    floor = (run["frames_rendered"] * frame + run["physics_s"]) / cores + compile_s * need / min(need, cores)
    print(f"\nfloor on this machine: {1e3 * frame:.1f} ms per still frame, the engine's {run['physics_s']:.0f} s "
          f"of physics, {compile_s:.1f} s per process's first picture; {need} processes on {cores} cores:")
    print(f"  {floor:.0f} s for this run's first pictures, frames and steps; the run took {wall + built:.0f} s, "
          f"{(wall + built) / floor:.1f} times its floor")


if __name__ == "__main__":
    main()

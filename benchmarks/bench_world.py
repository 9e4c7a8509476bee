"""World benchmark: render ms per frame, physics ms per move, is_safe ms, start-up s, and each
registered perception backend's ms per frame.

Goals (issue 2): <= 25 ms per 160x120 frame with all four images, <= 3 ms per is_safe; (issue
20) <= 5 ms per frame for perception=pointcloud.
Run: ``.venv/bin/python benchmarks/bench_world.py``.  Prints figures; asserts nothing.
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def startup_seconds() -> float:
    code = ("import time; t=time.perf_counter();"
            "from tests.conftest import compose; from ppsframework.world import build_world;"
            "w=build_world(compose()); w.body.senses(); print(time.perf_counter()-t)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    from ppsframework.world import build_world
    from tests.conftest import compose

    print(f"process start-up to first frame: {startup_seconds():.2f} s (includes the renderer's set-up)")
    w = build_world(compose())
    body = w.body
    body.hold_marker(True)
    body.place_blocks(body.random_placements(np.random.default_rng(0), 1)[0])
    body.senses()
    ts = []
    for _ in range(100):
        if hasattr(body, "forget_pictures"):
            body.forget_pictures()  # render every time (an unchanged scene's picture is reused)
        t = time.perf_counter()
        s = body.senses()
        ts.append(time.perf_counter() - t)
    print(f"senses (RGB + disparity + beam + proprioception): median {1e3 * np.median(ts):.1f} ms/frame")
    ts = []
    for _ in range(50):
        t = time.perf_counter()
        body.ground_truth(with_masks=True)
        ts.append(time.perf_counter() - t)
    print(f"ground-truth segmentation frame: median {1e3 * np.median(ts):.1f} ms")
    rng = np.random.default_rng(1)
    qs = [body.info.rest_q + rng.normal(0, 0.1 * body.info.ranges) for _ in range(300)]
    t = time.perf_counter()
    verdicts = [body.is_safe(q) for q in qs]
    dt = (time.perf_counter() - t) / len(qs)
    print(f"is_safe: {1e3 * dt:.2f} ms/check ({sum(map(bool, verdicts))}/{len(qs)} safe)")
    safe = [q for q, v in zip(qs, verdicts) if v][:40]
    free = getattr(body.p, "free_motion", None)
    for label, mode in (("simulated", False), ("free motion", True)):
        if free is None and mode:
            break
        if free is not None:
            body.p.free_motion = mode
        body.reset_arm()
        ts, steps = [], []
        q_prev = body.info.rest_q
        cost = getattr(body, "cost", None)
        before = dict(cost) if cost is not None else None
        for q in safe:
            t = time.perf_counter()
            body.move_through([q], 1.0)
            ts.append(time.perf_counter() - t)
            steps.append(np.max(np.abs(q - q_prev)))
            q_prev = q
        print(f"physics ({label}): median {1e3 * np.median(ts):.1f} ms per babble-sized move "
              f"(median largest joint change {np.median(steps):.2f} rad; {len(ts)} moves)")
        n = cost["physics_steps"] - before["physics_steps"] if cost is not None else 0
        if n:
            print(f"  of which physics steps: {n}, {1e3 * (cost['physics_s'] - before['physics_s']) / n:.3f} ms "
                  f"per step (the engine)")
    if free is not None:
        body.p.free_motion = free
    body.hold_marker(False)
    body.reset_arm()
    s = body.senses()
    for name in w.plugins.registry("perception").names():
        try:
            per = w.plugins.create("perception", name, {}, body.info)
        except ValueError as exc:
            print(f"perception {name}: not for this body ({exc})")
            continue
        per.objects(s)
        ts = []
        for _ in range(50):
            t = time.perf_counter()
            per.objects(s)
            ts.append(time.perf_counter() - t)
        th = []
        body.hold_marker(True)
        sh = body.senses()
        body.hold_marker(False)
        for _ in range(50):
            t = time.perf_counter()
            per.hand(sh)
            th.append(time.perf_counter() - t)
        print(f"perception {name}: objects median {1e3 * np.median(ts):.2f} ms/frame "
              f"({len(per.objects(s))} found), hand {1e3 * np.median(th):.2f} ms/frame")
    w.body.close()


if __name__ == "__main__":
    main()

"""PPS-graph benchmark: babbling rate, queries on a babbled and a synthetic 30,000-node graph,
densification time, memory per node, and the local Jacobian's accuracy on the real body.

Usage: ``.venv/bin/python benchmarks/bench_graph.py [RUN_DIR]`` where RUN_DIR holds a babbled
``graph.npz`` and its ``summary.json`` (e.g. from ``pps-run``); without it only the synthetic
figures are printed.  Goals (issue 3): 3000-node babble <= 90 s; candidate query <= 5 ms and
shortest path <= 50 ms at 30,000 nodes; (issue 19) every query <= 5 / 50 / 150 ms at 3k / 30k /
100k nodes, and the graph's memory at 100k.  Prints figures; asserts nothing.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ppsframework.graph import PPSGraph  # noqa: E402
from ppsframework.representation import HandRep  # noqa: E402

SHAPE = (120, 160)


def _median_ms(fn, args_list):
    ts = []
    for args in args_list:
        t = time.perf_counter()
        fn(*args)
        ts.append(time.perf_counter() - t)
    return 1e3 * float(np.median(ts))


def synthetic_graph(n: int, seed: int = 0) -> tuple[PPSGraph, float]:
    """A babble-like random walk in 7-D whose hand masks move over the image."""
    rng = np.random.default_rng(seed)
    g = PPSGraph(7, SHAPE)
    q = np.zeros(7)
    A = rng.normal(size=(7, 2)) * 15
    for i in range(n):
        q = np.clip(q + rng.normal(0, 0.3, 7), -2.5, 2.5)
        u, v = np.clip([80, 60] + q @ A / 3, 4, [155, 115]).astype(int)
        palm = np.zeros(SHAPE, bool)
        palm[v - 2:v + 3, u - 2:u + 3] = True
        hand = palm.copy()
        hand[v - 8:v + 1, u - 4:u + 5] = True
        d = 1.0 + 0.1 * np.tanh(q[0])
        c = np.array([u, v, d], float)
        g.add_node(q, 1.0, HandRep(palm, hand, np.array([d - .02, d + .02]), np.array([d - .05, d + .05]),
                                   c, c - [0, 3, 0], np.array([0, 3, 0.0])))
    t = time.perf_counter()
    g.finish()
    return g, time.perf_counter() - t


def query_figures(g: PPSGraph, label: str, rng) -> None:
    visible = np.nonzero(g.has_view)[0]
    targets = []
    for i in rng.choice(visible, 50):
        import cv2

        t = cv2.dilate(g.palm.get(int(i)).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
        targets.append((t, g.d_palm[i].astype(float)))
    cand_ms = _median_ms(lambda t, d: g.candidates(t, d), targets)
    goals = [(int(i),) for i in rng.choice(g.n_nodes, 50)]
    path_ms = _median_ms(lambda j: g.shortest_path(j), goals)
    swept_ms = _median_ms(lambda t, d: g.swept_intersects(t, d), targets[:10])
    jac_ms = _median_ms(lambda j: g.jacobian(j), [(int(i),) for i in rng.choice(visible, 50)])
    print(f"[{label}] {g.n_nodes} nodes, {g.n_edges} edges: candidate query {cand_ms:.2f} ms, "
          f"shortest path from home {path_ms:.2f} ms, local Jacobian {jac_ms:.2f} ms, swept-mask test "
          f"of every edge {swept_ms:.1f} ms; {g.nbytes() / g.n_nodes:.0f} bytes per node, "
          f"{g.nbytes() / 2**20:.0f} MiB in all")


def jacobian_accuracy(run_dir: Path, g: PPSGraph, trials: int = 60) -> None:
    """Move to q* = q_f + (c^t - c^p_f) Ĵ⁺ for targets <= 20 px from c^p_f; measure the palm."""
    from ppsframework.world import build_world
    from tests.conftest import compose

    cfg = json.loads((run_dir / "run.json").read_text())["config"]
    w = build_world(compose([f"body={cfg['body']['name']}", f"perception={cfg['perception']['name']}"]))
    body, per = w.body, w.perception
    body.hold_marker(True)
    rng = np.random.default_rng(0)
    deg = np.array([len(g.neighbours(i)) for i in range(g.n_nodes)])
    pool = np.nonzero(g.has_view & (deg >= 7))[0]
    errs, before, pred_errs = [], [], []
    for i in rng.permutation(pool):
        if len(errs) >= trials:
            break
        offset = rng.normal(size=2)
        offset *= rng.uniform(3, 20) / np.linalg.norm(offset)
        target = g.c_palm[i].astype(float) + [offset[0], offset[1], 0.0]
        q_star = g.corrected_q(int(i), target)
        if not body.is_safe(q_star):
            continue
        body.reset_arm(g.q[i], 1.0)
        body.move_through([q_star], 1.0)
        hand = per.hand(body.senses())
        if hand is None:
            continue
        errs.append(np.linalg.norm(hand.c_palm[:2] - target[:2]))
        before.append(np.linalg.norm(offset))
        J, _, _ = g.jacobian(int(i))
        pred = g.c_palm[i] + (q_star - g.q[i]) @ J
        pred_errs.append(np.linalg.norm(hand.c_palm[:2] - pred[:2]))
    body.close()
    print(f"[jacobian] {len(errs)} corrections of 3-20 px (median {np.median(before):.1f} px): "
          f"median palm-centre error after the move {np.median(errs):.2f} px "
          f"(90th percentile {np.percentile(errs, 90):.2f} px); median error of Ĵ's prediction "
          f"{np.median(pred_errs):.2f} px")


def main() -> None:
    rng = np.random.default_rng(0)
    if len(sys.argv) > 1:
        run_dir = Path(sys.argv[1])
        summary = json.loads((run_dir / "summary.json").read_text())["stages"]["babble"]
        n = summary["nodes"]
        secs = summary["babble_seconds_this_session"]
        print(f"[babble] {n} nodes in {secs:.1f} s of babbling ({n / secs:.1f} nodes/s), "
              f"densify {summary['densify_seconds']:.3f} s; rejections {summary['rejections']}")
        g = PPSGraph.load(run_dir / "graph.npz")
        query_figures(g, "babbled", rng)
        jacobian_accuracy(run_dir, g)
    # goals (issue 19): candidate, path and Jacobian queries <= 5 / 50 / 150 ms at 3k / 30k / 100k nodes
    for n in (3000, 30000, 100000):
        t = time.perf_counter()
        g, dens = synthetic_graph(n)
        print(f"[synthetic {n}] built in {time.perf_counter() - t:.1f} s; densify {dens:.2f} s")
        query_figures(g, f"synthetic {n}", rng)


if __name__ == "__main__":
    main()

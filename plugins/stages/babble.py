"""The ``babble`` stage: motor babbling into the PPS graph (the paper's section "Building a
Representation of Peripersonal Space").

From the rest pose, each step proposes q' = q + Δq with Δq_k ~ N(0, σ_k), σ_k = 0.1 · range(k),
and resamples until the body's safety check holds at q' and at intermediate points of the straight
joint-space motion to it (so every chain edge is safe by construction).  The arm moves there, the
percept's hand representation becomes the node.  Then the graph is densified with an edge between
every pair of nodes closer than the mean chain-edge length, and the home node is chosen.
"""
from __future__ import annotations

import collections
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ppsframework.curriculum import Stage, StageContext
from ppsframework.graph import PPSGraph
from ppsframework.hookspecs import hookimpl
from ppsframework.records import decode_mask, encode_mask, floats
from ppsframework.representation import HandRep
from ppsframework.senses import SAFETY_REASONS


@dataclass
class BabbleParams:
    nodes: int = 3000
    """Nodes in the graph, the rest pose included."""
    sigma_fraction: float = 0.1
    """σ_k as a fraction of joint k's range (the paper: 0.1)."""
    path_checks: int = 3
    """Intermediate points of each proposed motion that must also be safe."""
    max_tries: int = 20000
    """Proposals per step before giving up with an error (a body that is never safe)."""
    aperture: float = 1.0
    densify: bool = True
    densify_factor: float = 1.0
    """Edges join nodes closer than this times the mean chain-edge length (the paper: 1).  Small
    smoke-test graphs use more, so that their paths stay short."""


def _hand_record(hand: HandRep | None) -> dict | None:
    if hand is None:
        return None
    return {"palm": encode_mask(hand.palm), "hand": encode_mask(hand.hand),
            "d_palm": hand.d_palm, "d_hand": hand.d_hand, "c_palm": hand.c_palm,
            "c_hand": hand.c_hand, "g": hand.g}


def _hand_from_record(rec: dict | None, shape) -> HandRep | None:
    if rec is None:
        return None
    return HandRep(decode_mask(rec["palm"], shape), decode_mask(rec["hand"], shape),
                   floats(rec["d_palm"]), floats(rec["d_hand"]), floats(rec["c_palm"]),
                   floats(rec["c_hand"]), floats(rec["g"]))


class BabbleStage(Stage):
    """Motor babbling (rejection-sampled Gaussian steps) into a PPS graph, then densify."""

    params: BabbleParams

    def __init__(self, params: BabbleParams):
        super().__init__(params)
        if params.nodes < 2:
            raise ValueError(f"babble.params.nodes = {params.nodes}; allowed: >= 2")
        if not 0 < params.sigma_fraction <= 1:
            raise ValueError(f"babble.params.sigma_fraction = {params.sigma_fraction}; allowed: (0, 1]")
        if params.densify_factor <= 0:
            raise ValueError(f"babble.params.densify_factor = {params.densify_factor}; allowed: > 0")
        if params.path_checks < 0:
            raise ValueError(f"babble.params.path_checks = {params.path_checks}; allowed: >= 0")

    def _propose(self, ctx: StageContext, q: np.ndarray, step: int, sigma: np.ndarray):
        """Sample until safe; returns the new pose and the rejections by reason."""
        rng = ctx.rng(step)
        rejections: collections.Counter = collections.Counter()
        fractions = np.linspace(0, 1, self.params.path_checks + 2)[1:-1]
        for _ in range(self.params.max_tries):
            cand = q + rng.normal(0.0, sigma)
            verdict = ctx.safety(cand)
            if verdict:
                for f in fractions:
                    verdict = ctx.safety(q + f * (cand - q))
                    if not verdict:
                        break
            if verdict:
                return cand, rejections
            rejections[verdict.reason] += 1
        raise RuntimeError(f"babble step {step}: no safe proposal in {self.params.max_tries} tries "
                           f"from q = {np.round(q, 3).tolist()} (rejections: {dict(rejections)})")

    def run(self, ctx: StageContext) -> dict:
        p = self.params
        info = ctx.agent.info
        shape = (info.image_size[1], info.image_size[0])
        sigma = p.sigma_fraction * info.ranges
        graph = PPSGraph(info.n_joints, shape)
        done = ctx.records.records
        for rec in done:
            graph.add_node(floats(rec["q"]), rec["a"], _hand_from_record(rec["hand"], shape))
        ctx.world.hold_marker(True)
        t0 = time.perf_counter()
        if done:
            ctx.world.reset_arm(floats(done[-1]["q"]), p.aperture)
            q = floats(done[-1]["q"])
        else:
            ctx.world.reset_arm(info.rest_q, p.aperture)
            q = info.rest_q.copy()
        with ctx.progress(p.nodes, initial=len(done)) as bar:
            for i in range(len(done), p.nodes):
                rejections: dict = {}
                if i > 0:
                    target, rej = self._propose(ctx, q, i, sigma)
                    ctx.agent.move_through([target], p.aperture)
                    rejections = dict(rej)
                senses = ctx.agent.senses()
                hand = ctx.perception.hand(senses)
                truth = ctx.world.ground_truth()
                q = senses.q
                graph.add_node(q, senses.aperture, hand)
                ctx.records.append({"i": i, "q": q, "a": senses.aperture, "view": hand is not None,
                                    "rejections": rejections, "hand": _hand_record(hand),
                                    "truth": {"hand_position": truth.hand_position,
                                              **({"table": truth.table_corners} if i == 0 else {})}})
                if i == 0:
                    np.save(ctx.run_dir / "home_rgb.npy", senses.rgb)
                bar.update(1)
        babble_seconds = time.perf_counter() - t0
        ctx.world.hold_marker(False)
        t1 = time.perf_counter()
        graph.finish(densify=False)
        if p.densify:
            graph.densify(p.densify_factor * graph.mean_chain_length())
        home = graph.choose_home(info.rest_q)
        densify_seconds = time.perf_counter() - t1
        ctx.artifacts.save_graph(graph)
        rejections = collections.Counter()
        for rec in ctx.records.records:
            rejections.update(rec["rejections"])
        return {"nodes": graph.n_nodes, "chain_edges": int(graph.edge_chain.sum()),
                "edges": graph.n_edges,
                "nodes_without_view": int((~graph.has_view).sum()),
                "rejections": {r: int(rejections.get(r, 0)) for r in SAFETY_REASONS},
                "mean_chain_edge_length": round(graph.mean_chain_length(), 4),
                "home": home, "babble_seconds_this_session": round(babble_seconds, 2),
                "densify_seconds": round(densify_seconds, 3),
                "graph_bytes_per_node": round(graph.nbytes() / max(graph.n_nodes, 1), 1)}

    def report(self, run_dir: Path, name: str, summary: dict, records: list[dict]) -> list[str]:
        from plugins.stages.babble_figures import graph_figures

        figs = graph_figures(run_dir, name, records)
        lines = [f"## {name}: the PPS graph", "", "| figure | value |", "|---|---|"]
        for k, v in summary.items():
            lines.append(f"| {k} | {v} |")
        lines.append("")
        for title, rel in figs:
            lines += [f"**{title}**", "", f"![{title}]({rel})", ""]
        return lines


def make_babble(params: BabbleParams) -> BabbleStage:
    """Motor babbling into the PPS graph (rejection-sampled Gaussian steps), then densify."""
    return BabbleStage(params)


@hookimpl
def pps_register_stages(registry) -> None:
    registry.add("babble", make_babble, params=BabbleParams)

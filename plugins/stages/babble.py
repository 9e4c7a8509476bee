"""The ``babble`` stage: motor babbling into the PPS graph (the paper's section "Building a
Representation of Peripersonal Space").

From the rest pose, each step proposes q' = q + Δq with Δq_k ~ N(0, σ_k), σ_k = 0.1 · range(k),
and resamples until the body's safety check holds at q' and at intermediate points of the straight
joint-space motion to it (so every chain edge is safe by construction).  The arm moves there, the
percept's hand representation becomes the node.  Then the graph is densified with an edge between
every pair of nodes closer than the mean chain-edge length, and the home node is chosen.

The ways of the ``babble`` type, by ``seeding``: ``plain`` (the paper's, above), and beyond the
paper ``focused`` (more, in smaller steps, from the nodes whose palm is seen where blocks have
appeared), ``approach`` (from the nodes that approach blocks as the learned rule says) and
``jacobians`` (each joint moved a little at those nodes, the palm's change per radian kept as the
node's Jacobian).
"""
from __future__ import annotations

import collections
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from ppsframework.artifacts import artifact_ref, records_of
from ppsframework.config import bounded, stage_ref
from ppsframework.curriculum import Stage, StageContext
from ppsframework.graph import PPSGraph
from ppsframework.hookspecs import hookimpl
from ppsframework.records import decode_mask, decode_rep, encode_rep, floats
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
    max_tries: int = bounded(20000, ge=1)
    """Proposals per step before giving up with an error (a body that is never safe)."""
    aperture: float = bounded(1.0, ge=0.0, le=1.0)
    densify: bool = True
    densify_factor: float = 1.0
    """Edges join nodes closer than this times the mean chain-edge length (the paper: 1).  Small
    smoke-test graphs use more, so that their paths stay short."""


class NoSafeProposal(RuntimeError):
    """No safe pose among a babble step's proposals."""


def _rejection_counts(records: list[dict]) -> dict[str, int]:
    """Rejected proposals by reason over a stage's records."""
    counts: collections.Counter = collections.Counter()
    for rec in records:
        counts.update(rec["rejections"])
    return {r: int(counts.get(r, 0)) for r in SAFETY_REASONS}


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

    def _propose(self, ctx: StageContext, q: np.ndarray, step: int, sigma: np.ndarray,
                 mean: np.ndarray | None = None):
        """Sample until safe (a Gaussian step from q, or around ``mean`` when given; the motion
        from q is checked); returns the new pose and the rejections by reason."""
        rng = ctx.rng(step)
        rejections: collections.Counter = collections.Counter()
        fractions = np.linspace(0, 1, self.params.path_checks + 2)[1:-1]
        centre = q if mean is None else np.asarray(mean, float)
        for _ in range(self.params.max_tries):
            cand = centre + rng.normal(0.0, sigma)
            verdict = ctx.safety(cand)
            if verdict:
                for f in fractions:
                    verdict = ctx.safety(q + f * (cand - q))
                    if not verdict:
                        break
            if verdict:
                return cand, rejections
            rejections[verdict.reason] += 1
        raise NoSafeProposal(f"babble step {step}: no safe proposal in {self.params.max_tries} tries "
                             f"from q = {np.round(q, 3).tolist()} (rejections: {dict(rejections)})")

    def run(self, ctx: StageContext) -> dict:
        p = self.params
        info = ctx.agent.info
        shape = (info.image_size[1], info.image_size[0])
        sigma = p.sigma_fraction * info.ranges
        graph = PPSGraph(info.n_joints, shape)
        done = ctx.records.records
        for rec in done:
            graph.add_node(floats(rec["q"]), rec["a"], decode_rep(HandRep, rec["hand"], shape))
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
                                    "rejections": rejections, "hand": encode_rep(hand),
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
        return {"nodes": graph.n_nodes, "chain_edges": int(graph.edge_chain.sum()),
                "edges": graph.n_edges,
                "nodes_without_view": int((~graph.has_view).sum()),
                "rejections": _rejection_counts(ctx.records.records),
                "mean_chain_edge_length": round(graph.mean_chain_length(), 4),
                "home": home, "babble_seconds_this_session": round(babble_seconds, 2),
                "densify_seconds": round(densify_seconds, 3),
                "graph_bytes_per_node": round(graph.nbytes() / max(graph.n_nodes, 1), 1)}

    def report(self, run_dir: Path, name: str, summary: dict, records: list[dict]) -> list[str]:
        from ppsframework.plugins.stages.babble_figures import graph_figures

        figs = graph_figures(run_dir, name, records)
        lines = [f"## {name}: the PPS graph", "", "| figure | value |", "|---|---|"]
        for k, v in summary.items():
            lines.append(f"| {k} | {v} |")
        lines.append("")
        for title, rel in figs:
            lines += [f"**{title}**", "", f"![{title}]({rel})", ""]
        return lines


# ---------------------------------------------------------------------------- focused babbling
@dataclass
class FocusedBabbleParams(BabbleParams):
    nodes: int = 3000
    """Nodes added to the graph."""
    sigma_fraction: float = 0.05
    """σ_k of each step as a fraction of joint k's range."""
    region_from: str = stage_ref("observe_bumps")
    """The stage whose records show where blocks appear (their masks and depth ranges)."""
    graph_from: Optional[list[str]] = artifact_ref("graph", gather=True, records=True)
    """The stages whose records hold the graph's nodes, in the order they added them (left out:
    every earlier babble that added nodes)."""
    margin_px: int = 4
    """The region: every block mask seen there, grown by this many pixels ..."""
    depth_margin: float = 4.0
    """... and the disparities of those blocks, widened by this much (px)."""


def block_region(ctx: StageContext, region_from: str, margin_px: int, depth_margin: float,
                 shape) -> tuple[np.ndarray, np.ndarray]:
    """Where blocks have appeared: every block mask in ``region_from``'s records, grown by
    ``margin_px``, and the span of their disparities widened by ``depth_margin``."""
    from scipy import ndimage

    mask = np.zeros(shape, bool)
    lo, hi = np.inf, -np.inf
    for rec in records_of(ctx, region_from):
        for o in rec.get("objects", []):
            mask |= decode_mask(o["mask"], shape)
            lo, hi = min(lo, o["d_range"][0]), max(hi, o["d_range"][1])
    if not mask.any():
        raise ValueError(f"{ctx.name}: the records of {region_from!r} show no block; nothing to "
                         "focus on")
    if margin_px:
        mask = ndimage.binary_dilation(mask, iterations=margin_px)
    return mask, np.array([lo - depth_margin, hi + depth_margin])


def palm_inside(mask: np.ndarray, depth: np.ndarray, c) -> bool:
    """Is the palm centre ``c`` (u, v, d) inside the region (``mask``, disparity span ``depth``)?"""
    if not np.all(np.isfinite(c)):
        return False
    u, v = int(round(float(c[0]))), int(round(float(c[1])))
    return (0 <= v < mask.shape[0] and 0 <= u < mask.shape[1] and bool(mask[v, u])
            and depth[0] <= float(c[2]) <= depth[1])


class FocusedBabbleStage(BabbleStage):
    """More babbling where things happen: Gaussian steps (σ smaller than the first babble's)
    from the nodes whose palm is seen where blocks have appeared, until ``nodes`` nodes are
    added.  Each step starts at such a node (the arm is put back there: a pose it has visited)
    and its motion is checked like the first babble's, so each new node's chain edge joins it
    to the node it came from.  Then the whole graph is densified with the first babble's edge
    length; node indices and the home node stay as they were."""

    params: FocusedBabbleParams

    def __init__(self, params: FocusedBabbleParams):
        super().__init__(params)
        if params.margin_px < 0 or params.depth_margin < 0:
            raise ValueError(f"focused_babble margins must be >= 0 (margin_px = {params.margin_px}, "
                             f"depth_margin = {params.depth_margin})")

    def run(self, ctx: StageContext) -> dict:
        p = self.params
        info = ctx.agent.info
        shape = (info.image_size[1], info.image_size[0])
        sigma = p.sigma_fraction * info.ranges
        old = ctx.artifacts.graph
        region, depth = block_region(ctx, p.region_from, p.margin_px, p.depth_margin, shape)
        base = [rec for stage in p.graph_from or [] for rec in records_of(ctx, stage)]
        graph = PPSGraph(info.n_joints, shape)
        qs, parents = [], []
        for rec in base:  # babble's chain: each node's parent is the one before it
            graph.add_node(floats(rec["q"]), rec["a"], decode_rep(HandRep, rec["hand"], shape))
            qs.append(floats(rec["q"]))
            parents.append(int(rec.get("parent", len(parents) - 1)))
        n0 = len(base)
        if n0 != old.n_nodes:
            raise RuntimeError(f"{ctx.name}: the records of {', '.join(p.graph_from or []) or 'no stage'} hold {n0} nodes, "
                               f"the graph {old.n_nodes}; graph_from must name every stage that added nodes")
        is_seed = self._seed_rule(ctx, region, depth)
        seeds = [i for i in range(n0) if old.has_view[i] and is_seed(old.c_palm[i], old.g[i])]
        if not seeds:  # nothing to babble from: the graph stays as it is, and the summary says why
            return {"nodes": old.n_nodes, "added": 0, "edges": old.n_edges, "nodes_in_region_before": 0,
                    "nodes_in_region": 0, "region_px": int(region.sum()),
                    "region_depth": [round(float(depth[0]), 2), round(float(depth[1]), 2)],
                    "nodes_without_view": int((~old.has_view).sum()), "rejections": {}, "home": old.home,
                    "babble_seconds_this_session": 0.0,
                    "note": f"no node of the graph is one to start from (nodes {self._seed_text()}); "
                            "nothing was added"}
        seeds_before = len(seeds)
        seen_at = [old.c_palm[i].astype(float) for i in seeds]  # each seed's palm (u, v, d)
        aims = self._aims(ctx)

        def add(q, aperture, hand, parent) -> bool:
            """A new node reached from ``parent``; a seed when its palm is in the region."""
            graph.add_node(q, aperture, hand)
            qs.append(q)
            parents.append(parent)
            inside = hand is not None and is_seed(hand.c_palm, hand.g)
            if inside:
                seeds.append(len(qs) - 1)
                seen_at.append(np.asarray(hand.c_palm, float))
            return inside

        def start(step: int) -> tuple[int, np.ndarray | None, np.ndarray | None]:
            """The step's start node, the mean of its Gaussian step (None: the node itself) and
            the point it aims at (None: unsteered)."""
            if aims is None:
                return int(seeds[int(ctx.rng(step, 1).integers(len(seeds)))]), None, None
            aim = aims[int(ctx.rng(step, 2).integers(len(aims)))]
            k = int(np.argmin(np.linalg.norm(np.asarray(seen_at) - aim, axis=1)))
            delta = aim - seen_at[k]
            norm = float(np.linalg.norm(delta))
            if norm > p.steer_px:
                delta *= p.steer_px / norm
            return int(seeds[k]), old.translated_q(qs[seeds[k]], delta, limits=info.limits), aim

        for rec in ctx.records.records:
            add(floats(rec["q"]), rec["a"], decode_rep(HandRep, rec["hand"], shape), rec["parent"])
        ctx.world.place_blocks(None)  # babbling sees the hand alone, as the first babble did
        ctx.world.hold_marker(True)
        t0 = time.perf_counter()
        with ctx.progress(p.nodes, initial=len(ctx.records)) as bar:
            for k in range(len(ctx.records), p.nodes):
                step = n0 + k
                parent, mean, aim = start(step)
                ctx.world.reset_arm(qs[parent], p.aperture)
                try:
                    target, rej = self._propose(ctx, qs[parent], step, sigma, mean)
                    unreachable = False
                except NoSafeProposal:
                    if mean is None:
                        raise
                    # the steered mean lies where no pose is safe (past a joint limit, in the
                    # table): this step babbles around its start node instead
                    target, rej = self._propose(ctx, qs[parent], step, sigma, None)
                    unreachable = True
                ctx.agent.move_through([target], p.aperture)
                senses = ctx.agent.senses()
                hand = ctx.perception.hand(senses)
                truth = ctx.world.ground_truth()
                inside = add(senses.q, senses.aperture, hand, parent)
                rec = {"i": step, "q": senses.q, "a": senses.aperture,
                       "view": hand is not None, "parent": parent, "in_region": inside,
                       "rejections": dict(rej), "hand": encode_rep(hand),
                       "truth": {"hand_position": truth.hand_position}}
                if aim is not None:
                    rec["aim"] = aim.tolist()
                if unreachable:
                    rec["aim_unreachable"] = True
                ctx.records.append(rec)
                bar.update(1)
        seconds = time.perf_counter() - t0
        ctx.world.hold_marker(False)
        graph.finish(densify=False, parents=parents)
        threshold = p.densify_factor * old.mean_chain_length() if old.edge_chain.any() else None
        if p.densify:
            graph.densify(threshold)
        graph.home = old.home
        if len(old.jac_nodes):  # measure_jacobians ran before: its nodes keep their indices
            graph.set_measured_jacobians(old.jac_nodes, old.jac_values)
        ctx.artifacts.save_graph(graph)
        return {"nodes": graph.n_nodes, "added": p.nodes, "edges": graph.n_edges,
                "nodes_in_region_before": seeds_before, "nodes_in_region": len(seeds),
                "region_px": int(region.sum()),
                "region_depth": [round(float(depth[0]), 2), round(float(depth[1]), 2)],
                "nodes_without_view": int((~graph.has_view).sum()),
                "rejections": _rejection_counts(ctx.records.records),
                "home": graph.home, "babble_seconds_this_session": round(seconds, 2),
                **({"aims_unreachable": n_far} if (n_far := sum(bool(r.get("aim_unreachable"))
                                                                  for r in ctx.records.records)) else {})}

    heading = "babbling where blocks appear"

    def _aims(self, ctx: StageContext) -> np.ndarray | None:
        """Where steered steps aim, (u, v, d) rows; None: unsteered steps from random seeds."""
        return None

    def _seed_rule(self, ctx: StageContext, region: np.ndarray, depth: np.ndarray):
        """Which nodes steps start from: is_seed(c^p, g).  Here: the palm where blocks appeared."""
        return lambda c, g: palm_inside(region, depth, c)

    def _seed_text(self) -> str:
        return "whose palm is seen where blocks appeared"

    def report(self, run_dir: Path, name: str, summary: dict, records: list[dict]) -> list[str]:
        from ppsframework.plugins.stages.babble_figures import graph_figures

        lines = [f"## {name}: {self.heading}", "",
                 f"{summary['added']} nodes added in steps of σ = {self.params.sigma_fraction} · range "
                 f"from nodes {self._seed_text()} ({summary['region_px']} px, "
                 f"disparity {summary['region_depth'][0]}–{summary['region_depth'][1]}); such nodes: "
                 f"{summary['nodes_in_region_before']} before, {summary['nodes_in_region']} after. "
                 f"The graph now has {summary['nodes']} nodes and {summary['edges']} edges."
                 + (f" **{summary['note']}.**" if summary.get("note") else ""), ""]
        for title, rel in graph_figures(run_dir, name, records, chain=False):
            lines += [f"**{title}** (the added nodes)", "", f"![{title}]({rel})", ""]
        return lines


@dataclass
class ApproachBabbleParams(FocusedBabbleParams):
    nodes: int = 1000
    approach_from: Optional[str] = artifact_ref("approach")
    """The stage whose approach rule (its C(g_f, o)) the new nodes should offer."""
    tolerance: float = 0.25
    """A node is a seed when |C(g, o) - rule| is at most this, o being the major axis of the
    block seen nearest its palm."""
    steer_px: float = 0.0
    """0: each step starts at a random seed.  > 0 (goal-directed babbling): each step aims at the
    centre of a block seen in ``region_from``, drawn at random; it starts at the seed whose palm
    is seen nearest that centre, and its Gaussian step is centred on the pose that would move
    the palm toward it by at most this many px (through Ĵ⁺ of the graph before the stage)."""


class ApproachBabbleStage(FocusedBabbleStage):
    """Babbling for the approach the agent has learned (beyond the paper): like focused_babble,
    but the steps start only from nodes whose palm is seen where blocks appeared *and* whose
    gripper vector meets the nearest seen block's major axis at the learned cosine.  The grasp
    stages after it choose among more nodes that approach as the rule says."""

    params: ApproachBabbleParams
    heading = "babbling for the learned approach"

    def _seed_text(self) -> str:
        text = ("whose palm is seen where blocks appeared and whose gripper vector meets the nearest "
                f"seen block's major axis at the learned cosine (within {self.params.tolerance})")
        if self.params.steer_px:
            text += (f"; each step aimed at a seen block's centre, from the seed nearest it, "
                     f"its palm moved toward it by up to {self.params.steer_px} px")
        return text

    def __init__(self, params: ApproachBabbleParams):
        super().__init__(params)
        if not 0 <= params.tolerance <= 2:
            raise ValueError(f"approach_babble tolerance = {params.tolerance}; allowed: 0 to 2")
        if not params.steer_px >= 0:
            raise ValueError(f"approach_babble steer_px = {params.steer_px}; allowed: >= 0 (0: unsteered)")

    def _aims(self, ctx: StageContext) -> np.ndarray | None:
        """With ``steer_px``: the centre of every block seen in ``region_from``."""
        if not self.params.steer_px:
            return None
        return np.array([floats(o["centre"]) for rec in records_of(ctx, self.params.region_from)
                         for o in rec.get("objects", [])])

    def _seed_rule(self, ctx: StageContext, region: np.ndarray, depth: np.ndarray):
        from ppsframework.actions.behaviours import cosine

        rule = float(ctx.artifacts.learned(self.params.approach_from)["approach"]["g_f~o"])
        blocks = [(floats(o["centre"]), floats(o["o"])) for rec in records_of(ctx, self.params.region_from)
                  for o in rec.get("objects", [])]
        centres = np.array([c for c, _ in blocks])

        def is_seed(c, g) -> bool:
            if not palm_inside(region, depth, c):
                return False
            o = blocks[int(np.argmin(np.linalg.norm(centres - np.asarray(c, float), axis=1)))][1]
            return abs(cosine(g, o) - rule) <= self.params.tolerance

        return is_seed


@dataclass
class MeasureJacobiansParams:
    delta: float = 0.03
    """Each joint's small motion from the node (rad)."""
    region_from: str = stage_ref("observe_bumps")
    """The stage whose records show where blocks appear; the nodes whose palm is seen there are
    measured."""
    margin_px: int = 4
    depth_margin: float = 4.0
    aperture: float = bounded(1.0, ge=0.0, le=1.0)


class MeasureJacobiansStage(Stage):
    """Small motions where things happen: at each node whose palm is seen where blocks have
    appeared, the arm (holding the marker, as in babbling) moves each joint in turn by ``delta``
    from the node and looks at its palm; the changes of (u, v, d) per radian are the node's
    Jacobian, which the graph then uses instead of a least-squares fit over neighbours up to
    0.7 rad away.  Each motion is checked like a babbling step; a node whose joint cannot move
    either way safely, or whose palm is not seen after a motion, keeps the fit."""

    params: MeasureJacobiansParams

    def __init__(self, params: MeasureJacobiansParams):
        super().__init__(params)
        if not params.delta > 0:
            raise ValueError(f"measure_jacobians delta = {params.delta}; allowed: > 0 (rad)")
        if params.margin_px < 0 or params.depth_margin < 0:
            raise ValueError(f"measure_jacobians margins must be >= 0 (margin_px = {params.margin_px}, "
                             f"depth_margin = {params.depth_margin})")

    def _measure(self, ctx: StageContext, q0: np.ndarray) -> tuple[np.ndarray | None, dict]:
        p, lim = self.params, ctx.agent.info.limits
        ctx.world.reset_arm(q0, p.aperture)  # a pose babbling reached
        h0 = ctx.perception.hand(ctx.agent.senses())
        if h0 is None:
            return None, {"why": "palm not seen at the node"}
        J, steps = np.zeros((len(q0), 3)), []
        for j in range(len(q0)):
            for sign in (1.0, -1.0):
                dq = np.zeros(len(q0))
                dq[j] = sign * p.delta
                q1 = q0 + dq
                if lim[j, 0] <= q1[j] <= lim[j, 1] and ctx.safety(q1) and ctx.safety(q0 + dq / 2):
                    break
            else:
                return None, {"why": f"joint {j} cannot move safely", "c0": h0.c_palm}
            ctx.world.reset_arm(q0, p.aperture)
            ctx.agent.move_through([q1], p.aperture)
            senses = ctx.agent.senses()
            h1 = ctx.perception.hand(senses)
            if h1 is None:
                return None, {"why": f"palm not seen after moving joint {j}", "c0": h0.c_palm}
            J[j] = (h1.c_palm - h0.c_palm) / (senses.q[j] - q0[j])
            steps.append(float(senses.q[j] - q0[j]))
        return J, {"why": None, "c0": h0.c_palm, "steps": steps}

    def run(self, ctx: StageContext) -> dict:
        p = self.params
        info = ctx.agent.info
        graph = ctx.artifacts.graph
        region, depth = block_region(ctx, p.region_from, p.margin_px, p.depth_margin,
                                     (info.image_size[1], info.image_size[0]))
        nodes = [i for i in range(graph.n_nodes)
                 if graph.has_view[i] and palm_inside(region, depth, graph.c_palm[i])]
        ctx.world.place_blocks(None)
        ctx.world.hold_marker(True)
        t0 = time.perf_counter()
        with ctx.progress(len(nodes), initial=len(ctx.records)) as bar:
            for k in range(len(ctx.records), len(nodes)):
                J, info_k = self._measure(ctx, graph.q[nodes[k]].astype(float))
                ctx.records.append({"i": k, "node": nodes[k], "jacobian": J, **info_k})
                bar.update(1)
        ctx.world.hold_marker(False)
        done = [r for r in ctx.records.records if r["jacobian"] is not None]
        graph.set_measured_jacobians([r["node"] for r in done], [floats(r["jacobian"]) for r in done])
        ctx.artifacts.save_graph(graph)
        why = collections.Counter(r["why"] for r in ctx.records.records if r["why"])
        return {"nodes_in_region": len(nodes), "measured": len(done), "not_measured": dict(why),
                "seconds_this_session": round(time.perf_counter() - t0, 2)}

    def report(self, run_dir: Path, name: str, summary: dict, records: list[dict]) -> list[str]:
        missed = ", ".join(f"{k}: {v}" for k, v in summary["not_measured"].items()) or "none"
        return [f"## {name}", "", f"Jacobians measured by small motions of each joint at "
                f"{summary['measured']} of the {summary['nodes_in_region']} nodes whose palm is seen "
                f"where blocks appeared (not measured: {missed}).", ""]


def make_measure_jacobians(params: MeasureJacobiansParams) -> MeasureJacobiansStage:
    """Each joint moved a little at the nodes where blocks appear -> those nodes' Jacobians."""
    return MeasureJacobiansStage(params)


def make_focused_babble(params: FocusedBabbleParams) -> FocusedBabbleStage:
    """More babbling with smaller steps from the nodes whose palm is where blocks appeared."""
    return FocusedBabbleStage(params)


def make_approach_babble(params: ApproachBabbleParams) -> ApproachBabbleStage:
    """More babbling from the nodes that approach blocks as the learned rule says."""
    return ApproachBabbleStage(params)


def make_babble(params: BabbleParams) -> BabbleStage:
    """Motor babbling into the PPS graph (rejection-sampled Gaussian steps), then densify."""
    return BabbleStage(params)


@hookimpl
def pps_register_stages(registry) -> None:
    registry.add("babble", make_babble, params=BabbleParams, variant=("seeding", "plain"), default=True,
                 produces=("graph",))
    registry.add("babble", make_focused_babble, params=FocusedBabbleParams, variant=("seeding", "focused"),
                 produces=("graph",))
    registry.add("babble", make_approach_babble, params=ApproachBabbleParams, variant=("seeding", "approach"),
                 produces=("graph",))
    registry.add("babble", make_measure_jacobians, params=MeasureJacobiansParams, variant=("seeding", "jacobians"))

"""Learning what keeps a motion off obstacles (issue 21, beyond the paper).

``learn_obstacles`` reads the records of reaches made among several objects with no avoidance
(``reach`` with ``n_blocks`` > 1), and for every trial and every object but the target asks:
how far did the motion meet that object, and did the agent see it bumped?  "How far" is the
intersection group (``GROUP_NAMES``: mask and depth, mask only, depth only, neither) of the
traversed edges' swept masks and depth ranges, and of the final hand's, with the object as seen
at home: the most intersecting group along the motion (3 > 2 > 1 > 0).  "Bumped" is the
learned bump detector on the object's IOU, the agent's own observation.  From P(bump | group)
it learns which groups a plan leaves out: every group whose bump rate is above that of the
motions that met the object in neither (the rate no avoiding can lower: a target pushed into
its neighbour), as the paper leaves out of a reach's path the edges it had seen bump the target
("a bump has never been observed when s ∩ t = ∅ ∧ D(s) ∩ D(t) = ∅").
"""
from __future__ import annotations

from typing import Optional
from dataclasses import dataclass

import numpy as np

from ppsframework.actions.behaviours import hand_groups, swept_groups
from ppsframework.artifacts import artifact_ref
from ppsframework.config import bounded, stage_ref
from ppsframework.curriculum import Stage, StageContext
from ppsframework.features import GROUP_NAMES
from ppsframework import artifacts
from ppsframework.hookspecs import hookimpl
from ppsframework.learning import group_table
from ppsframework.records import decode_rep
from ppsframework.representation import ObjectRep
from ppsframework.plugins.stages import common


@dataclass
class LearnObstaclesParams:
    from_stage: str = stage_ref("reach_among_blocks")
    """A stage of trials among several objects, made with no avoidance."""
    detector_from: Optional[str] = artifact_ref("bump_detector")
    min_trials: int = bounded(3, ge=1)
    """A group is judged on this many examples; one with fewer is left out of plans (nothing
    says it is safe)."""


def traversed_edges(graph, rec: dict) -> list[int]:
    """The edges a trial's forward motion went along: the path up to where it stopped."""
    path = [int(n) for n in rec["plan"].get("path") or []]
    stop = common.stop_node(rec) if path else None
    if stop is None:
        return []
    upto = path[:path.index(stop) + 1]
    return [graph.edge_index(a, b) for a, b in zip(upto, upto[1:])]


def motion_group(graph, rec: dict, obj: ObjectRep) -> int:
    """The most intersecting group of a trial's motion with ``obj``: its traversed edges' and
    its final node's hand (the final motion off the graph ends at the corrected final pose,
    whose hand the final node's stands for)."""
    edges = traversed_edges(graph, rec)
    codes = [int(c) for c in swept_groups(graph, obj)[edges]] if edges else []
    nf = rec["plan"].get("final_node")
    if nf is not None:
        codes.append(int(hand_groups(graph, obj)[int(nf)]))
    return max(codes, default=0)


def obstacles_seen_bumped(rec: dict, detector) -> list[str]:
    """The labels of a trial's obstacles (the objects but the target, as seen at home) whose IOU
    the learned bump detector calls a bump: what the agent saw the motion knock."""
    ious = rec["observed"]["ious"]
    return [o["label"] for o in rec.get("obstacles") or [] if detector.is_rare(ious.get(o["label"], 1.0))]


def exclusion_rule(table: dict[int, dict], min_trials: int) -> dict:
    """The groups a plan leaves out, from P(bump | group): those above the ``neither`` group's
    rate (the lowest rate when that group has too few examples) and those with too few examples,
    ordered as they are given up (the least bump-prone first; those with too few examples
    before them)."""
    judged = {g: row for g, row in table.items() if row["trials"] >= min_trials}
    base = judged[0]["p"] if 0 in judged else min((row["p"] for row in judged.values()), default=0.0)
    risky = [g for g, row in judged.items() if g != 0 and row["p"] > base]
    unknown = [g for g in (1, 2, 3) if g not in judged]
    order = unknown + sorted(risky, key=lambda g: (table[g]["p"], g))
    return {"exclude": order, "names": [GROUP_NAMES[g] for g in order], "base_rate": base}


class LearnObstaclesStage(Stage):
    """P(obstacle bump | how far the motion met it) over reaches among obstacles -> the groups
    plans keep off."""

    needs_world = False

    def run(self, ctx: StageContext) -> dict:
        p = self.params
        graph = ctx.artifacts.graph
        detector = artifacts.learned_artifacts(ctx, p)["bump_detector"]
        groups, bumps, trials = [], [], 0
        for rec in artifacts.records_of(ctx, p.from_stage):
            others = rec.get("obstacles") or []
            trials += bool(others)
            for o in others:
                obj = decode_rep(ObjectRep, o, graph.image_shape)
                groups.append(motion_group(graph, rec, obj))
                bumps.append(detector.is_rare(rec["observed"]["ious"].get(obj.label, 1.0)))
        if not groups:
            raise LookupError(f"learn_obstacles: the records of {p.from_stage!r} hold no obstacles "
                              "(a reach stage with n_blocks > 1 records them)")
        table = group_table(groups, bumps)
        rule = exclusion_rule(table, p.min_trials)
        return {"trials": trials, "examples": len(groups), "obstacle_bumps": int(sum(bumps)),
                "table": {GROUP_NAMES[g]: row for g, row in table.items()},
                "excluded": rule["names"], "base_rate": round(rule["base_rate"], 3),
                "learned": {"obstacles": {"exclude": rule["exclude"], "names": rule["names"]}}}

    def report(self, run_dir, name, summary, records) -> list[str]:
        lines = [f"## {name}: which motions bump an obstacle", "",
                 f"Over {summary['trials']} reaches among obstacles ({summary['examples']} obstacle "
                 f"sightings, {summary['obstacle_bumps']} seen bumped): P(bump) by how far the motion met "
                 "the obstacle (its most intersecting edge or final hand).", "",
                 "| met in | bumped / motions | P(bump) |", "|---|---|---|"]
        for g in (3, 2, 1, 0):
            row = summary["table"].get(GROUP_NAMES[g])
            if row:
                lines.append(f"| {GROUP_NAMES[g]} | {row['bumps']} / {row['trials']} | {row['p']:.0%} |")
        kept = ", ".join(summary["excluded"]) or "nothing"
        return lines + ["", f"Plans keep off what meets an obstacle in: **{kept}** (above the "
                        f"{summary['base_rate']:.0%} of motions that met it in neither).", ""]


def make_learn_obstacles(params: LearnObstaclesParams) -> LearnObstaclesStage:
    """Learn from reaches among obstacles which intersections with them a plan leaves out."""
    return LearnObstaclesStage(params)


@hookimpl
def pps_register_stages(registry) -> None:
    registry.add("learn_obstacles", make_learn_obstacles, params=LearnObstaclesParams,
                 produces=("obstacles",))

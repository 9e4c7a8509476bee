"""Stages of the paper's section "Learning a Reliable Reach Action".

observe_bumps        random trajectories among three blocks until the rare IOU cluster has 20
learn_intersection   P(bump | group) for every intersection feature -> the candidate criterion
trials skill reach   one reach method on a placement set; the method is the tree it builds
                     (selection random | candidates | nearest, jacobian on/off)
learn_nearest        P(bump | f < k) for every centre feature -> the selection rule
sweep choice push    (beyond the paper) the final reach at each push-through length -> the length
sweep choice pace    (beyond the paper) the reach among obstacles at each pace -> the pace
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from ppsframework.actions.services import WatchParams
from ppsframework.actions.trees import create_explore_tree, create_reach_tree, run_tree, write_tree
from ppsframework.artifacts import artifact_ref
from ppsframework.config import bounded, placement_stream, stage_ref
from ppsframework.curriculum import Stage, StageContext
from ppsframework.features import GROUP_NAMES, features_of_kind
from ppsframework import artifacts
from ppsframework.hookspecs import hookimpl
from ppsframework.learning import CLUSTERINGS, group_table, p_below_k, prefer_first, tied_curves, two_clusters
from ppsframework.records import decode_mask, encode_rep, jsonable, trial_records
from ppsframework.plugins.stages import common
from ppsframework.plugins.stages.obstacles import obstacles_seen_bumped
from ppsframework.plugins.stages.trials import outcome_counts, parallel_calls, run_trials


# ---------------------------------------------------------------------------- observe_bumps
@dataclass
class ObserveBumpsParams:
    min_rare: int = bounded(20, ge=1)
    """Stop when the smaller IOU cluster has this many members (the paper: 20)."""
    max_trials: int = bounded(1000, ge=1)
    """Give up after this many trajectories (reported plainly if the cluster is still small)."""
    min_trials: int = bounded(10, ge=1)
    n_blocks: int = bounded(3, ge=1)
    clustering: str = "mixture"
    """How the IOU values are split in two (``ppsframework.learning.two_clusters``): "kmeans"
    (the midpoint of the gap between the clusters) or "mixture" (the usual cluster as a
    Gaussian whose spread is at least one pixel of a typical block mask, the rare one as
    uniform)."""
    watch: WatchParams = field(default_factory=WatchParams)

    def __post_init__(self):
        if self.clustering not in CLUSTERINGS:
            raise ValueError(f"observe_bumps clustering = {self.clustering!r}; allowed: "
                             f"{', '.join(CLUSTERINGS)}")


def explore_trajectory(ctx: StageContext, i: int, n_blocks: int, watch) -> dict:
    """Trajectory ``i`` of ``observe_bumps``: ``n_blocks`` blocks placed at random, a random
    trajectory from home watching them, and its record."""
    graph = ctx.artifacts.graph
    placement = ctx.world.random_placements(ctx.rng(i, 1), 1, n_blocks)[0]
    ctx.world.reset_arm(graph.q[graph.home], 1.0)
    ctx.world.place_blocks(placement)
    out = run_tree(create_explore_tree(), common.services(ctx, i, {}, watch))
    truth = common.truth_of_blocks(ctx.world.ground_truth())
    return jsonable({"i": i, "placement": placement.xy, "plan": out.get("plan", {}),
                     "forward": out.get("forward"),
                     "objects": [encode_rep(o) for o in out.get("objects", {}).values()],
                     "observed": {"ious": out["outcome"]["ious"]}, "truth": truth, "trace": out["trace"]})


class ObserveBumpsStage(Stage):
    """Random trajectories among three blocks; the IOU boundary becomes the bump detector."""

    def run(self, ctx: StageContext) -> dict:
        p = self.params
        graph = ctx.artifacts.graph
        tree = create_explore_tree()
        write_tree(tree, ctx.run_dir / "trees", ctx.name)
        ious = [v for r in ctx.records.records for v in r["observed"]["ious"].values()]
        areas = [int(decode_mask(o["mask"], graph.image_shape).sum())
                 for r in ctx.records.records for o in r["objects"]]

        def resolution() -> float:
            """The IOU's resolution: one pixel of the median block mask seen so far."""
            return 1.0 / max(float(np.median(areas)), 1.0) if areas else 0.0

        def clusters_now():
            return two_clusters(ious, p.clustering, resolution())

        def enough(i: int) -> bool:
            """The stopping rule, asked before trajectory ``i``."""
            return len(ious) >= 2 and i >= p.min_trials and clusters_now().rare_count >= p.min_rare

        # A trajectory depends only on its index, so with workers a batch of them runs at once;
        # the rule is still asked before each in order, and the batch's trajectories after the
        # stop are left out: the records are the sequential run's.
        batch = 2 * ctx.workers if ctx.workers > 1 else 1
        i, stopped = len(ctx.records), False
        with ctx.progress(p.max_trials, initial=len(ctx.records)) as bar:
            while i < p.max_trials and not stopped and not enough(i):
                todo = list(range(i, min(i + batch, p.max_trials)))
                jobs = [(j, p.n_blocks, p.watch) for j in todo]
                results = (parallel_calls(ctx, explore_trajectory, jobs) if len(todo) > 1
                           else (explore_trajectory(ctx, *job) for job in jobs))
                for j, rec in zip(todo, results):
                    if enough(j):
                        stopped = True
                        break
                    ctx.records.append(rec)
                    ious += list(rec["observed"]["ious"].values())
                    areas += [int(decode_mask(o["mask"], graph.image_shape).sum()) for o in rec["objects"]]
                    bar.update(1)
                i = todo[-1] + 1
        clusters = clusters_now()
        truth_moves = sum(t["displaced"] for r in ctx.records.records for t in r["truth"].values())
        rare_ok = clusters.rare_count >= p.min_rare
        return {"trajectories": len(ctx.records), "iou_values": len(ious),
                "rare_cluster": clusters.rare_count, "iou_boundary": round(clusters.boundary, 4),
                "clustering": p.clustering,
                "iou_resolution": round(resolution(), 4),
                "kmeans_boundary": round(two_clusters(ious).boundary, 4),
                "true_block_moves": int(truth_moves),
                "note": "" if rare_ok else f"stopped at max_trials with only {clusters.rare_count} rare values",
                "learned": {"bump_detector": clusters.as_dict()}}

    def report(self, run_dir: Path, name: str, summary: dict, records: list[dict]) -> list[str]:
        from ppsframework.plugins.stages import reach_figures

        rel = reach_figures.iou_clusters(run_dir, name, records, summary)
        return [f"## {name}: observing bumps", "",
                f"{summary['trajectories']} trajectories, {summary['iou_values']} IOU values, "
                f"{summary['rare_cluster']} in the rare cluster (boundary IOU "
                f"{summary['iou_boundary']}, {summary.get('clustering', 'kmeans')} clustering"
                + (f"; k-means would put it at {summary['kmeans_boundary']}"
                   if summary.get("clustering") == "mixture" else "")
                + f"); the ground truth saw {summary['true_block_moves']} "
                "block moves. The paper: 102 trajectories, 306 IOU values, 21 rare.", "",
                f"![IOU clusters]({rel})", ""]


# ---------------------------------------------------------------------------- learn_intersection
@dataclass
class LearnIntersectionParams:
    from_stage: str = stage_ref("observe_bumps")
    detector_from: Optional[str] = artifact_ref("bump_detector")
    min_trials: int = bounded(3, ge=1)
    """A group needs this many examples to be chosen."""
    prefer: list[str] = field(default_factory=lambda: ["p_f"])
    """Features the evidence cannot tell apart (the same P(bump | group) from as many examples)
    go to the first of these (the paper's p_f), not to a name."""


class LearnIntersectionStage(Stage):
    """For every intersection feature and group, P(bump | group) over the explore records."""

    def run(self, ctx: StageContext) -> dict:
        p = self.params
        graph = ctx.artifacts.graph
        detector = artifacts.learned_artifacts(ctx, p)["bump_detector"]
        records = artifacts.records_of(ctx, p.from_stage)
        pred = graph.predecessors()
        feats = features_of_kind(ctx.plugins, "intersection")
        groups = {name: [] for name in feats}
        bumps = []
        for rec in records:
            nf = common.stop_node(rec)
            for obj in rec["objects"]:
                s = common.situation_from_record(graph, obj, pred)
                for name, f in feats.items():
                    groups[name].append(int(f(graph, s)[nf]))
                bumps.append(detector.is_rare(rec["observed"]["ious"].get(obj["label"], 0.0)))
        tables = {name: group_table(g, bumps) for name, g in groups.items()}
        # the highest P(bump | group), then the most examples, then the more specific group
        rows = [((row["p"], row["trials"], g), name) for name, table in tables.items()
                for g, row in table.items() if row["trials"] >= p.min_trials]
        if not rows:
            raise RuntimeError(f"no intersection group has {p.min_trials} examples in {p.from_stage}")
        top = max(key for key, _ in rows)
        tied = prefer_first(sorted(name for key, name in rows if key == top), tuple(p.prefer))
        best = (tied[0], top[2], top[0])
        feature = best[0]
        order = [g for g, row in sorted(tables[feature].items(), key=lambda kv: -kv[1]["p"])
                 if row["p"] > 0 and row["trials"] >= p.min_trials]
        learned = {"intersection": {"feature": feature, "order": order + [None],
                                    "names": [GROUP_NAMES[g] for g in order] + ["any node"]},
                   "tables": {n: {GROUP_NAMES[g]: r for g, r in t.items()} for n, t in tables.items()}}
        return {"examples": len(bumps), "bumps": int(sum(bumps)), "feature": feature,
                "best_group": GROUP_NAMES[best[1]], "best_p": round(best[2], 3),
                "fallbacks": " -> ".join(learned["intersection"]["names"][1:]),
                **({"tied": tied} if len(tied) > 1 else {}), "learned": learned}

    def report(self, run_dir, name, summary, records) -> list[str]:
        learned = artifacts.Artifacts(run_dir).learned(name)
        lines = [f"## {name}: which intersections make a bump likely", "",
                 "P(bump | group) over the observe_bumps examples (bumps / examples). The paper: "
                 "p_f with mask and depth 64%, then depth only 14%, then any node 1%.", "",
                 "| feature | " + " | ".join(GROUP_NAMES[g] for g in (3, 2, 1, 0)) + " |",
                 "|---|---|---|---|---|"]
        for feat, table in learned["tables"].items():
            cells = []
            for g in (3, 2, 1, 0):
                r = table.get(GROUP_NAMES[g])
                cells.append(f"{100 * r['p']:.0f}% ({r['bumps']}/{r['trials']})" if r else "–")
            lines.append(f"| {feat} | " + " | ".join(cells) + " |")
        lines += ["", f"Learned criterion: **{summary['feature']} / {summary['best_group']}**, "
                  f"fallbacks: {summary['fallbacks']}." + tie_note(summary), ""]
        return lines


def tie_note(summary: dict) -> str:
    """A sentence naming a tie the evidence left (empty when there was none)."""
    tied = summary.get("tied")
    if not tied:
        return ""
    return (f" The evidence could not tell {', '.join(tied)} apart; {tied[0]} was taken as the first of "
            "them in params.prefer (or by name when prefer names none of them).")


# ---------------------------------------------------------------------------- reach
@dataclass
class ReachParams:
    selection: str = "random"
    """random | candidates | nearest"""
    jacobian: bool = False
    placements: str = placement_stream("train")
    """train | test | eval (further unseen placements, beyond the paper)"""
    trials: int = bounded(40, ge=1)
    aperture: float = bounded(1.0, ge=0.0, le=1.0)
    retries: int = bounded(12, ge=0)
    """Repeats after an occlusion (each replays the path up to where the last pass stopped)."""
    detector_from: Optional[str] = artifact_ref("bump_detector")
    intersection_from: Optional[str] = artifact_ref("intersection")
    selection_from: Optional[str] = artifact_ref("selection")
    push: bool = False
    """Carry the final motion on through the target by the length ``push_from`` learned
    (beyond the paper)."""
    push_from: Optional[str] = artifact_ref("push", when="push")
    n_blocks: int = bounded(1, ge=1)
    """Blocks placed per trial; the first is the target unless ``target`` names one."""
    target: str = ""
    """The target's label (the experimenter names it); empty: the largest object seen."""
    avoid_obstacles: bool = False
    """Keep the final hand and the path off every object but the target (beyond the paper);
    the summary then counts the trials that moved an obstacle (ground truth)."""
    obstacles_from: Optional[str] = artifact_ref("obstacles", when="avoid_obstacles")
    """With ``avoid_obstacles``: the stage that learned what keeps off an obstacle
    (``learn_obstacles``); empty: what meets one in mask and depth."""
    speed_from: Optional[str] = artifact_ref("speed")
    """The stage that learned the pace the motions go at (``speed_sweep``); empty: the body's
    own (beyond the paper)."""
    watch: WatchParams = field(default_factory=WatchParams)


def reach_learned(ctx: StageContext, p: ReachParams) -> dict:
    """What a reach uses of what earlier stages learned (a push only when it pushes)."""
    learned = artifacts.learned_artifacts(ctx, p)
    if not p.push:
        learned.pop("push", None)
    return learned


def reach_tree_factory(p: ReachParams, push: bool | None = None):
    return functools.partial(create_reach_tree, p.selection, p.jacobian, p.retries, p.target or None,
                             p.push if push is None else push, p.avoid_obstacles)


def _set_up_reaches(ctx: StageContext, p: ReachParams):
    """A reach stage's learned choices, tree factory (its tree written) and placements."""
    make = reach_tree_factory(p)
    write_tree(make(), ctx.run_dir / "trees", ctx.name)
    return reach_learned(ctx, p), make, common.placements(ctx, p.placements, p.trials, p.n_blocks)


def reaches_summary(records: list[dict], p: ReachParams) -> dict:
    """:func:`reach_summary`, with the obstacle counts of :func:`obstacle_summary` among several
    blocks."""
    out = reach_summary(records, p)
    if p.n_blocks > 1:
        out.update(obstacle_summary(records))
    return out


class ReachStage(Stage):
    """Reach the single target block on each placement with the configured method."""

    def __init__(self, params: ReachParams):
        super().__init__(params)
        check_reach(params)

    def run(self, ctx: StageContext) -> dict:
        p = self.params
        learned, make, places = _set_up_reaches(ctx, p)
        run_trials(ctx, places, make, learned, p)
        out = reaches_summary(ctx.records.records, p)
        if p.speed_from:
            out["speed"] = learned["speed"]
        return out

    def report(self, run_dir, name, summary, records) -> list[str]:
        from ppsframework.plugins.stages import reach_figures

        rel = reach_figures.placement_map(run_dir, name, records)
        return [f"## {name}", "", f"method: selection={summary['selection']}, "
                f"jacobian={summary['jacobian']}, placements={summary['placements']}; "
                f"observed bump at the final node {summary['observed_bump_final']}/{summary['trials']}, "
                f"anywhere {summary['observed_bump_any']}, ground truth {summary['true_bump']}"
                + (f"; no candidate for {summary['no_candidate']} placement(s)" if summary.get("no_candidate") else ""),
                "", f"![placements]({rel})", ""]


def check_reach(params: ReachParams) -> None:
    """A reach policy's parameters agree with each other (raised before any trial runs)."""
    create_reach_tree(params.selection, params.jacobian)  # validates the method
    if params.selection != "random" and not params.intersection_from:
        raise ValueError(f"reach selection {params.selection!r} needs intersection_from "
                         "(the stage that learned the candidate criterion)")
    if params.selection == "nearest" and not params.selection_from:
        raise ValueError("reach selection 'nearest' needs selection_from (the stage that "
                         "learned the centre feature)")
    if params.push and not params.push_from:
        raise ValueError("reach push needs push_from (the stage that learned the push-through length)")
    if params.obstacles_from and not params.avoid_obstacles:
        raise ValueError("reach obstacles_from needs avoid_obstacles: true (the rule is what the "
                         "avoiding keeps off)")


def obstacle_summary(records: list[dict]) -> dict:
    """Trials among obstacles (ground truth): how many moved an obstacle (a block other than
    the target), and how many bumped the target with no obstacle moved."""
    moved = clean = 0
    for r in trial_records(records):
        label = (r.target or {}).get("label")
        others = [b for name, b in (r.truth.blocks or {}).items() if name != label]
        hit = any(b.get("displaced") for b in others)
        moved += hit
        clean += bool(r.truth.bump) and not hit
    n = len(records)
    return {"obstacle_moved": moved, "clean_bump": clean,
            "clean_bump_rate": round(clean / n, 3) if n else 0.0,
            "no_obstacle_moved_rate": round((n - moved) / n, 3) if n else 0.0}


def run_sweep(ctx: StageContext, key: str, values: list[float], places, make, learned: dict, p) -> None:
    """The trials on ``places`` once per value of the learned choice ``key`` (each record
    carrying it as ``key``), the values in order, from where the records end."""
    for k, v in enumerate(values):
        if len(ctx.records) >= (k + 1) * p.trials:
            continue
        run_trials(ctx, places, make, {**learned, key: v}, p, first=k * p.trials, extra=lambda _i, v=v: {key: v})


# ---------------------------------------------------------------------------- push_sweep
@dataclass
class PushSweepParams(ReachParams):
    selection: str = "nearest"
    jacobian: bool = True
    values: list[float] = field(default_factory=lambda: [0.0, 0.125, 0.25, 0.5])
    """Push-through lengths tried, in the target's major-axis lengths."""


class PushSweepStage(Stage):
    """The final reach on the training placements with each push-through length (beyond the
    paper); keeps the length whose reaches the agent saw bump the target at the final node most
    often (the shortest on ties).  Its summary is the chosen length's reaches."""

    def __init__(self, params: PushSweepParams):
        super().__init__(params)
        create_reach_tree(params.selection, params.jacobian)  # validates the method
        if not params.values or any(not (v >= 0) for v in params.values):
            raise ValueError(f"values = {params.values}; allowed: a non-empty "
                             "list of lengths >= 0 (target major-axis lengths)")
        if not (params.intersection_from and params.selection_from):
            raise ValueError("the push sweep needs intersection_from and selection_from (the final reach's choices)")

    def run(self, ctx: StageContext) -> dict:
        p = self.params
        learned = reach_learned(ctx, p)
        make = reach_tree_factory(p, push=True)
        write_tree(make(), ctx.run_dir / "trees", ctx.name)
        places = common.placements(ctx, p.placements, p.trials, 1)
        lengths = [float(v) for v in p.values]
        run_sweep(ctx, "push", lengths, places, make, learned, p)
        per = {str(v): reach_summary([r for r in ctx.records.records if r["push"] == v], p) for v in lengths}
        best = max(lengths, key=lambda v: (per[str(v)]["observed_bump_final"], -v))
        table = {k: {c: s[c] for c in ("observed_bump_final", "observed_bump_any", "true_bump")}
                 for k, s in per.items()}
        return {**per[str(best)], "push": best, "per_length": table, "learned": {"push": best}}

    def report(self, run_dir, name, summary, records) -> list[str]:
        from ppsframework.plugins.stages import reach_figures

        rel = reach_figures.placement_map(run_dir, name, [r for r in records if r["push"] == summary["push"]])
        lines = [f"## {name}", "", f"Learned push-through: **{summary['push']}** target major-axis "
                 "lengths beyond the target centre (most bumps seen at the final node).", "",
                 "| push | bump at final node | anywhere | ground truth |", "|---|---|---|---|"]
        lines += [f"| {k} | {v['observed_bump_final']} | {v['observed_bump_any']} | {v['true_bump']} |"
                  for k, v in summary["per_length"].items()]
        return lines + ["", f"![placements]({rel})", ""]


# ---------------------------------------------------------------------------- speed_sweep
@dataclass
class SpeedSweepParams(ReachParams):
    selection: str = "nearest"
    jacobian: bool = True
    placements: str = placement_stream("practice2")
    values: list[float] = field(default_factory=lambda: [1.0, 0.7, 0.4])
    """The paces tried, fractions of the body's own (in (0, 1]); ties go to the first listed."""


def best_pace(per_speed: dict[str, dict], speeds: list[float]) -> float:
    """The pace whose reaches the agent saw bump the target at the final node with no obstacle
    seen bumped most often (``clean_bump_seen`` of ``per_speed[str(pace)]``); the first of
    ``speeds`` on ties."""
    return max(speeds, key=lambda v: (per_speed[str(v)]["clean_bump_seen"], -speeds.index(v)))


class SpeedSweepStage(Stage):
    """The reach as configured (among obstacles, avoiding them, say) on fresh placements at each
    pace in ``values`` (beyond the paper); keeps the pace whose reaches the agent saw bump the
    target at the final node while it saw no obstacle bumped most often (the first listed on
    ties).  Its summary is the chosen pace's reaches, with every pace's agent and ground-truth
    counts beside."""

    def __init__(self, params: SpeedSweepParams):
        super().__init__(params)
        check_reach(params)
        if params.speed_from:
            raise ValueError("speed_from must be empty (the pace sweep sets the pace)")
        if not params.values or any(not (0.0 < v <= 1.0) for v in params.values) \
                or len(set(params.values)) != len(params.values):
            raise ValueError(f"values = {params.values}; allowed: a non-empty list "
                             "of distinct fractions > 0 and <= 1 of the body's pace")

    def run(self, ctx: StageContext) -> dict:
        p = self.params
        learned, make, places = _set_up_reaches(ctx, p)
        speeds = [float(v) for v in p.values]
        run_sweep(ctx, "speed", speeds, places, make, learned, p)
        detector = learned["bump_detector"]
        table = {}
        for v in speeds:
            recs = [r for r in ctx.records.records if r["speed"] == v]
            seen = [bool(obstacles_seen_bumped(r, detector)) for r in recs]
            s = reaches_summary(recs, p)
            row = {c: s[c] for c in ("observed_bump_final", "true_bump", "obstacle_moved", "clean_bump") if c in s}
            row["obstacle_seen_bumped"] = int(sum(seen))
            row["clean_bump_seen"] = int(sum(r["observed"]["bump_final"] and not b for r, b in zip(recs, seen)))
            table[str(v)] = row
        best = best_pace(table, speeds)
        out = reaches_summary([r for r in ctx.records.records if r["speed"] == best], p)
        return {**out, "speed": best, "per_speed": table, "learned": {"speed": best}}

    def report(self, run_dir, name, summary, records) -> list[str]:
        from ppsframework.plugins.stages import reach_figures

        rel = reach_figures.placement_map(run_dir, name, [r for r in records if r["speed"] == summary["speed"]])
        lines = [f"## {name}", "", f"Learned pace: **{summary['speed']}** of the body's own (most reaches "
                 "the agent saw bump the target at the final node with no obstacle seen bumped).", "",
                 "| pace | agent: target bumped, no obstacle seen bumped | agent: obstacle seen bumped "
                 "| target bumped (truth) | obstacle moved (truth) |", "|---|---|---|---|---|"]
        lines += [f"| {k} | {v['clean_bump_seen']} | {v['obstacle_seen_bumped']} | {v['true_bump']} | "
                  f"{v.get('obstacle_moved', '-')} |" for k, v in summary["per_speed"].items()]
        return lines + ["", f"![placements]({rel})", ""]


def reach_summary(records: list[dict], p: ReachParams) -> dict:
    """A reach stage's figures: the agent's verdicts beside ground truth, and its method."""
    records = trial_records(records)
    n = len(records)
    fin = sum(r.observed.bump_final for r in records)
    anyb = sum(r.observed.bump_any for r in records)
    true = sum(r.truth.bump for r in records)
    no_cand = sum(1 for r in records if (r.candidate_group or {}).get("level", 0) > 0)
    failed = [r.failed_at for r in records if r.status != "SUCCESS"]
    return {"trials": n, "observed_bump_final": int(fin), "observed_bump_any": int(anyb),
            "true_bump": int(true), "reliability_final": round(fin / n, 3) if n else 0.0,
            "reliability_true": round(true / n, 3) if n else 0.0,
            "false_negatives": int(sum(r.truth.bump and not r.observed.bump_any for r in records)),
            "false_positives": int(sum(r.observed.bump_any and not r.truth.bump for r in records)),
            "no_candidate": int(no_cand), "failed_trees": len(failed),
            **outcome_counts(records),
            "selection": p.selection, "jacobian": p.jacobian, "placements": p.placements}


# ---------------------------------------------------------------------------- learn_nearest
@dataclass
class LearnNearestParams:
    from_stage: str = stage_ref("reach_candidates")
    detector_from: Optional[str] = artifact_ref("bump_detector")
    quantiles: list[float] = bounded(default_factory=lambda: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0],
                                     ge=0.0, le=1.0)
    """Thresholds k at these quantiles of each feature's values (features differ in units)."""
    min_trials: int = bounded(3, ge=1)
    prefer: list[str] = field(default_factory=lambda: ["f_c"])
    """Features whose curves the evidence cannot tell apart go to the first of these (the
    paper's f_c), not to a name."""


class LearnNearestStage(Stage):
    """P(bump | f < k) for every centre feature over the candidate-reach records."""

    def run(self, ctx: StageContext) -> dict:
        p = self.params
        graph = ctx.artifacts.graph
        records = [r for r in artifacts.trials_of(ctx, p.from_stage) if r.target]
        feats = features_of_kind(ctx.plugins, "centre")
        bumps = [r.observed.bump_any for r in records]
        values = {name: [] for name in feats}
        for r in records:
            s = common.situation_from_record(graph, r.target, np.full(graph.n_nodes, -1))
            nf = int(r.plan["final_node"])
            for name, f in feats.items():
                values[name].append(float(f(graph, s)[nf]))
        curves, ks = {}, {}
        for name, v in values.items():
            arr = np.asarray(v)
            finite = arr[np.isfinite(arr)]
            k = np.quantile(finite, p.quantiles) * (1 + 1e-9) + 1e-12 if len(finite) else np.zeros(len(p.quantiles))
            ks[name] = k.tolist()
            curves[name] = p_below_k(arr, bumps, k)
            for c, q in zip(curves[name], p.quantiles):
                c["quantile"] = q
        tied = tied_curves(curves, p.min_trials, tuple(p.prefer))
        best = tied[0]
        return {"examples": len(records), "bumps": int(sum(bumps)), "feature": best,
                **({"tied": tied} if len(tied) > 1 else {}),
                "learned": {"selection": {"feature": best, "rule": "nearest candidate by " + best},
                            "curves": curves}}

    def report(self, run_dir, name, summary, records) -> list[str]:
        from ppsframework.plugins.stages import reach_figures

        learned = artifacts.Artifacts(run_dir).learned(name)
        rel = reach_figures.feature_curves(run_dir, name, learned["curves"])
        return [f"## {name}: which centre feature predicts a bump", "",
                f"Learned selection rule: **{learned['selection']['rule']}** "
                "(the paper chose f_c, the nearest candidate)." + tie_note(summary), "", f"![P(bump | f)]({rel})", ""]


# ---------------------------------------------------------------------------- registration
def make_observe_bumps(params: ObserveBumpsParams) -> ObserveBumpsStage:
    """Random trajectories among three blocks until the rare IOU cluster is big enough."""
    return ObserveBumpsStage(params)


def make_learn_intersection(params: LearnIntersectionParams) -> LearnIntersectionStage:
    """Conditional bump probability of each intersection group -> the candidate criterion."""
    return LearnIntersectionStage(params)


def make_reach(params: ReachParams) -> ReachStage:
    """Reach one target block on the training or test placements with a given method."""
    return ReachStage(params)


def make_learn_nearest(params: LearnNearestParams) -> LearnNearestStage:
    """P(bump | f < k) for each centre feature -> the final-node selection rule."""
    return LearnNearestStage(params)


def make_speed_sweep(params: SpeedSweepParams) -> SpeedSweepStage:
    """The reach at each pace -> the pace with most target bumps and no obstacle seen bumped."""
    return SpeedSweepStage(params)


def make_push_sweep(params: PushSweepParams) -> PushSweepStage:
    """The final reach with each push-through length -> the length with most bumps seen."""
    return PushSweepStage(params)


@hookimpl
def pps_register_stages(registry) -> None:
    registry.add("observe_bumps", make_observe_bumps, params=ObserveBumpsParams, produces=("bump_detector",))
    registry.add("learn_intersection", make_learn_intersection, params=LearnIntersectionParams,
                 produces=("intersection",))
    registry.add("trials", make_reach, params=ReachParams, variant=("skill", "reach"))
    registry.add("sweep", make_push_sweep, params=PushSweepParams, produces=("push",), variant=("choice", "push"))
    registry.add("sweep", make_speed_sweep, params=SpeedSweepParams, produces=("speed",), variant=("choice", "pace"))
    registry.add("learn_nearest", make_learn_nearest, params=LearnNearestParams, produces=("selection",))

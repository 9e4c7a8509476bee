"""The learned skills on objects they were not learned on (issue 21, beyond the paper).

``objects`` with ``skill: grasp`` puts each of a list of scenes' objects (``conf/scene/<name>.yaml``, one object
each) on the table in turn and runs the learned grasp on unseen placements, unchanged (nothing is
learned from these trials).  Its summary's ``generalisation`` table gives, per object, the trials,
the agent's bumps and grasps and the ground truth's, and whether the agent ever grasped it; the
report draws the table.  The paper leaves "testing for generalization to different objects or
orientations" as future work.
"""
from __future__ import annotations

import dataclasses
from typing import Optional
from dataclasses import dataclass, field

import numpy as np

from ppsframework.actions.trees import write_tree
from ppsframework.artifacts import artifact_ref
from ppsframework.config import bounded, placement_stream
from ppsframework.curriculum import Stage, StageContext
from ppsframework import artifacts
from ppsframework.hookspecs import hookimpl
from ppsframework.records import TrialRecord, trial_records
from ppsframework.plugins.stages import common
from ppsframework.plugins.stages.grasp import (GraspParams, best_option, check_policy, grasp_params, grasp_summary,
                                               grasp_tree_factory, learned_aperture, learned_policy,
                                               sweep_rolls, wrist_example)
from ppsframework.plugins.stages.reach import ReachParams, reach_tree_factory, reach_learned, check_reach
from ppsframework.plugins.stages.trials import outcome_counts, run_trials

OBJECTS = ["block_3cm", "one_block", "block_5cm", "block_6cm", "cylinder", "block_lying", "block_rotated"]


def object_scenes(objects: list[str]) -> dict:
    """The scenes named by a stage's ``objects`` (``conf/scene/<name>.yaml``), each of one object;
    a repeated, unknown or many-object name raises, naming the field and what is allowed."""
    from ppsframework.world import load_scene

    if not objects or len(set(objects)) != len(objects):
        raise ValueError(f"objects = {objects}; allowed: distinct scene names")
    scenes = {}
    for name in objects:
        scene = load_scene(name)  # an unknown name raises, naming the known ones
        if len(scene.blocks) != 1:
            raise ValueError(f"objects: scene {name!r} has {len(scene.blocks)} "
                             "objects; allowed: scenes of one object")
        scenes[name] = scene
    return scenes


def for_each_object(ctx: StageContext, scenes: dict, n: int, placements: str, run) -> None:
    """Each object's ``n`` trials in turn, skipping the objects whose trials are recorded (a
    resumed stage): the object on the table, its placements drawn from the ``placements``
    stream, then ``run(first, places, scene, name)`` (``first``: its first trial's index)."""
    try:
        for k, (name, scene) in enumerate(scenes.items()):
            if len(ctx.records) >= (k + 1) * n:
                continue  # resumed: this object's trials are recorded
            ctx.world.use_scene(scene)  # placements that keep this object in view and apart
            run(k * n, common.placements(ctx, placements, n, 1), scene, name)
    finally:
        ctx.world.use_scene(None)


def object_rows(names: list[str], records: list[dict]) -> dict[str, list[TrialRecord]]:
    """A stage's trial records by the object they were on (the record's ``object``)."""
    typed = trial_records(records)
    return {name: [r for r, raw in zip(typed, records) if raw.get("object") == name] for name in names}


def object_table(run_dir, name: str, summary: dict, skill: str, columns: list[str], cells) -> tuple[str, list[str]]:
    """A per-object stage's chart (its relative path) and the report's table: a row per object
    of the ``generalisation`` table, ``cells(row, trials)`` giving the ``columns``' cells."""
    from ppsframework.plugins.stages import grasp_figures

    rel = grasp_figures.generalisation_chart(run_dir, name, summary["generalisation"], skill=skill)
    lines = [f"## {name}", "", f"The learned {skill}, unchanged, on other objects ({summary['placements']} "
             "placements, never used for learning); the agent's verdict, ground truth in brackets.", "",
             "| object | trials | " + " | ".join(columns) + " |", "|---|---|" + "---|" * len(columns)]
    for obj, row in summary["generalisation"].items():
        lines.append(f"| {obj} | {row['trials']} | " + " | ".join(cells(row, max(row["trials"], 1))) + " |")
    return rel, lines


@dataclass
class GraspObjectsParams(GraspParams):
    objects: list[str] = field(default_factory=lambda: list(OBJECTS))
    """Scenes of ``conf/scene/``, one object each: the objects, in this order.  ``one_block`` is
    the object the skills were learned on (4 x 4 x 10 cm, upright), as a reference row."""
    placements: str = placement_stream("eval")
    """Unseen placements: the eval stream (never used for learning)."""
    trials: int = bounded(40, ge=1)
    """Trials per object."""
    keep_learning: bool = False


class GraspObjectsStage(Stage):
    """The learned grasp, unchanged, on each object of ``objects`` on unseen placements."""

    def __init__(self, params: GraspObjectsParams):
        super().__init__(params)
        check_policy(params)
        if params.keep_learning:
            raise ValueError("keep_learning = True; allowed: False (an evaluation "
                             "learns nothing from its trials)")
        self._scenes = object_scenes(params.objects)

    def run(self, ctx: StageContext) -> dict:
        p, learned = learned_policy(ctx, self.params)
        learned["wrist_examples"] = list(learned.get("wrist_examples", []))
        make = grasp_tree_factory(p)
        write_tree(make(), ctx.run_dir / "trees", ctx.name)
        for_each_object(ctx, self._scenes, self.params.trials, self.params.placements,
                        lambda first, places, scene, name: run_trials(
                            ctx, places, make, learned, p, aperture=learned_aperture(p, learned), first=first,
                            extra=lambda _i: {"object": name}, scene=scene))
        return self.summarise(ctx.records.records)

    def summarise(self, records: list[dict]) -> dict:
        table = {}
        for name, recs in object_rows(self.params.objects, records).items():
            counts = outcome_counts(recs)
            table[name] = {"trials": len(recs), "bump": int(sum(r.observed.bump_any for r in recs)),
                           "true_bump": int(sum(r.truth.bump for r in recs)), "grasp": counts["grasp"],
                           "true_grasp": counts["true_grasp"], "palmar_bump": counts["palmar_bump"],
                           "miss": counts["miss"], "graspable": counts["grasp"] > 0}
        total = {k: sum(row[k] for row in table.values())
                 for k in ("trials", "bump", "true_bump", "grasp", "true_grasp")}
        return {**total, "objects": len(table), "placements": self.params.placements,
                "never_grasped": [k for k, row in table.items() if not row["graspable"]],
                "generalisation": table}

    def report(self, run_dir, name, summary, records):
        rel, lines = object_table(run_dir, name, summary, "grasp", ["bump", "grasp", "Palmar bump without grasp"],
                                  lambda row, n: [f"{row['bump'] / n:.0%} ({row['true_bump'] / n:.0%})",
                                                  f"{row['grasp'] / n:.0%} ({row['true_grasp'] / n:.0%})",
                                                  str(row["palmar_bump"])])
        if summary["never_grasped"]:
            lines += ["", "Never grasped by the agent's own verdict, so not graspable by this policy as far "
                      f"as its outcomes tell: {', '.join(summary['never_grasped'])}."]
        return lines + ["", f"![grasp and bump by object]({rel})", ""]


@dataclass
class PracticeObjectsParams(GraspObjectsParams):
    placements: str = placement_stream("practice")
    """Fresh placements the agent may learn on (never the eval ones)."""
    trials: int = bounded(20, ge=1)
    """Practice grasps per object."""
    keep_learning: bool = True
    values: int = bounded(9, ge=2)
    """Wrist rolls in the sweep of each failed practice grasp, evenly over the last joint's range."""
    cosines: list[float] = bounded(default_factory=list, ge=-1.0, le=1.0)
    """Values of C(g_f, o) to compare on each object first (``trials`` grasps each, on the same
    practice placements, nothing learned from them); the one that grasped it most (the outcome
    order of ``compare_approaches``; the learned rule's on ties) is then that object's approach,
    for its practice and, learned as ``approaches_by_shape``, for a later grasp's
    ``approach_by_shape_from``.  Empty: the learned rule's for every object."""
    along: bool = False
    """(with ``cosines``; beyond the paper) Compare beside the cosines approaching along the mean
    gripper vector g_f of ``along_from``'s grasps (the agent's verdict; a sweep's repeats of one
    pose left out) at their final nodes, as the agent saw them: the candidate whose g_f reaches
    furthest along it."""
    along_from: Optional[list[str]] = artifact_ref("object_grasps", when="along", gather=True, records=True)
    """With ``along``: the stages whose grasps give the direction (left out: every earlier
    practice on objects)."""


class PracticeObjectsStage(GraspObjectsStage):
    """Learning on a mix of objects (the paper's future work): for each object of ``objects`` in
    turn, the learned grasp on fresh practice placements, each success joining the wrist
    examples with the target's major axis as seen (so a grasp with ``wrist_by_shape`` takes its
    roll from objects seen alike), then each practice trial that bumped the object without
    grasping it repeated over a sweep of the wrist roll, the centre of its longest successful
    run a new example.  With ``cosines``, each object's practice first compares those approaches
    and keeps the best for it.  Learns those new examples of every object (``wrist_examples``,
    for a later stage's ``wrist_from``) and, with ``cosines``, each object's approach
    with its mean o as seen (``approaches_by_shape``); its summary's ``generalisation`` table is
    the practice grasps', ``new_examples`` the examples each object gave."""

    def __init__(self, params: PracticeObjectsParams):
        if params.placements == "eval":
            raise ValueError("placements = 'eval'; allowed: a stream other than eval "
                             "(the unseen placements evaluations use)")
        if params.along and not params.cosines:
            raise ValueError("along = True needs cosines (approaching along is compared beside them); "
                             "allowed: cosines set, or along false")
        if params.along and not params.along_from:
            raise ValueError("along = True needs along_from: no earlier practice on objects grasped anything "
                             "to approach along; allowed: an earlier objects stage with skill: practice")
        super().__init__(dataclasses.replace(params, keep_learning=False))
        self.params = params

    def run(self, ctx: StageContext) -> dict:
        p, learned = learned_policy(ctx, self.params)
        joint = ctx.agent.info.wrist_joint
        examples = list(learned.get("wrist_examples", []))
        new: list[dict] = []
        per_object: dict[str, int] = {}
        lim = ctx.agent.info.limits[joint]
        rolls = np.linspace(lim[0], lim[1], self.params.values)
        make = grasp_tree_factory(p)
        sweep = grasp_params(p, wrist=True)
        write_tree(make(), ctx.run_dir / "trees", ctx.name)
        n, offset = self.params.trials, 0
        rule = dict(learned.get("approach") or {})
        shapes: list[dict] = []
        chosen: dict[str, dict] = {}
        by_shape = list(learned.get("approaches_by_shape") or [])
        along = approach_along(ctx, self.params.along_from) if self.params.along else None
        try:
            for name in self.params.objects:
                scene = self._scenes[name]
                ctx.world.use_scene(scene)
                places = common.placements(ctx, p.placements, n, 1)
                # with cosines this object's approach is chosen here; else a former stage's by shape
                mine = {**learned, "approaches_by_shape": [] if self.params.cosines else by_shape}
                if self.params.cosines:  # compare the approaches on this object first
                    options = {str(float(c)): {**rule, "g_f~o": float(c)} for c in self.params.cosines}
                    if along is not None:
                        options["along"] = {**rule, "along": along}
                    per = {}
                    for key, approach in options.items():
                        run_trials(ctx, places, make, {**mine, "approach": approach,
                                                       "wrist_examples": examples + new}, p,
                                   aperture=learned_aperture(p, learned), first=offset, scene=scene,
                                   extra=lambda _i, name=name, key=key: {"object": name, "phase": "compare",
                                                                         **_option_fields(key)})
                        per[key] = grasp_summary(ctx.records.records[offset:offset + n])
                        offset += n
                    best = best_option(per, rule.get("g_f~o", self.params.cosines[0]))
                    mine["approach"] = options[best]
                    axes = [r["target"]["o"] for r in ctx.records.records[offset - n * len(options):offset]
                            if r.get("target")]
                    if axes:
                        shapes.append({"name": name, "o": np.mean(np.asarray(axes, float), axis=0).tolist(),
                                       "g_f~o": options[best]["g_f~o"],
                                       **({"along": along} if best == "along" else {})})
                    chosen[name] = best if best == "along" else float(best)
                start = offset
                before = len(new)
                taught = run_trials(ctx, places, make, lambda _i, mine=mine: {**mine, "wrist_examples": examples + new},
                                    p, aperture=learned_aperture(p, learned), first=start, scene=scene,
                                    new_examples=(lambda r: artifacts.new_example(r, joint))
                                    if self.params.keep_learning else None,
                                    extra=lambda _i, name=name: {"object": name, "phase": "practice"})
                new += taught
                practice = [TrialRecord.from_json(r) for r in ctx.records.records[start:start + n]]
                offset = start + n
                sources = [r for r in practice if r.observed.bump_any and not r.observed.grasp
                           and r.plan.get("q_corrected") is not None]
                outcomes, swept = sweep_rolls(
                    ctx, sources, [places[r.i - start] for r in sources], rolls, mine, sweep,
                    first=offset, scene=scene,
                    extra=lambda _j, src, roll, name=name: {
                        "object": name, "phase": "sweep", "source_trial": src.i, "wrist": roll})
                for src, ok in zip(sources, outcomes):
                    example = wrist_example(src, ok, rolls, joint, axis=True)
                    if example is not None:
                        new.append(example)
                offset += swept
                per_object[name] = len(new) - before
        finally:
            ctx.world.use_scene(None)
        practice = [r for r in ctx.records.records if r.get("phase") == "practice"]
        out = self.summarise(practice)
        out = {**out, "sweep_trials": sum(r.get("phase") == "sweep" for r in ctx.records.records),
               "new_examples": per_object}
        learned_out = {"wrist_examples": new}
        if self.params.cosines:
            out["approaches"] = chosen
            out["compare_trials"] = sum(r.get("phase") == "compare" for r in ctx.records.records)
            compared = {e["name"] for e in shapes}  # a former stage's entries for the objects not compared here
            learned_out["approaches_by_shape"] = [e for e in by_shape if e.get("name") not in compared] + shapes
            if along is not None:
                out["along"] = along
        return {**out, "learned": learned_out}


def _option_fields(key: str) -> dict:
    """What a compare trial's record says of the approach it tried."""
    return {"approach_along": True} if key == "along" else {"g_f~o": float(key)}


def approach_along(ctx: StageContext, stages: list[str]) -> list[float]:
    """``along_from``: the mean gripper vector of the grasps of ``stages``
    (:func:`mean_gripper_vector`)."""
    recs = [r for s in stages for r in artifacts.trials_of(ctx, s)]
    v = mean_gripper_vector(ctx.artifacts.graph, recs)
    if v is None:
        raise LookupError(f"along_from = {stages}: none of their trials grasped (the agent's "
                          "verdict) at a node with a gripper vector; allowed: finished stages with such a grasp")
    return v


def vectors_at_final_nodes(graph, recs: list[TrialRecord]) -> list[tuple[TrialRecord, np.ndarray]]:
    """(record, the graph's finite g at its final node) for each trial of ``recs`` but a sweep's
    repeats of one pose, trials with no final node and final nodes with no view."""
    out = [(r, graph.g[n].astype(float)) for r in recs
           if r.extra.get("phase") != "sweep" and (n := r.plan.get("final_node")) is not None
           and graph.has_view[n]]
    return [(r, g) for r, g in out if np.all(np.isfinite(g))]


def mean_gripper_vector(graph, recs: list[TrialRecord]) -> list[float] | None:
    """The gripper vector g_f (u, v, d) the agent's grasps among ``recs`` reached their target
    along, on the mean: the graph's g at each grasp's final node (a sweep's repeats of one pose,
    and nodes with no view, left out); None when there is none."""
    gs = [g for r, g in vectors_at_final_nodes(graph, recs) if r.observed.grasp]
    return np.mean(gs, axis=0).tolist() if gs else None


@dataclass
class LearnGripperLengthParams:
    from_stages: Optional[list[str]] = artifact_ref("object_grasps", gather=True, records=True)
    """Finished grasp stages whose grasps that bumped their target (the agent's verdict; a
    sweep's repeats of one pose left out) are the evidence (left out: every earlier practice on
    objects)."""
    max_rate: float = bounded(0.05, ge=0.0, le=1.0)
    """The shortest length kept: the longest L such that the grasps whose final node's gripper
    vector was seen shorter than L held at most this fraction of the time ..."""
    min_trials: int = bounded(20, ge=1)
    """... over at least this many grasps; none such: no length is learned (0)."""


def gripper_lengths(graph, recs: list[TrialRecord]) -> tuple[np.ndarray, np.ndarray]:
    """(|g_f| in (u, v, d) at each grasp's final node, held by the agent's verdict) over the
    grasps of ``recs`` that bumped their target (a sweep's repeats and nodes with no view left
    out)."""
    rows = [(float(np.linalg.norm(g)), bool(r.observed.grasp)) for r, g in vectors_at_final_nodes(graph, recs)
            if r.observed.bump_any]
    return np.array([x for x, _ in rows], float), np.array([h for _, h in rows], bool)


def shortest_worth(lengths: np.ndarray, held: np.ndarray, max_rate: float, min_trials: int) -> float:
    """The longest L among ``lengths`` such that the grasps shorter than L number at least
    ``min_trials`` and held at most ``max_rate`` of the time; 0 when there is none.

    >>> shortest_worth(np.array([1., 2., 3., 4., 5.]), np.array([0, 0, 0, 1, 1], bool), 0.0, 2)
    4.0
    """
    order = np.argsort(lengths, kind="stable")
    x, h = lengths[order], held[order].astype(int)
    below = np.concatenate([[0], np.cumsum(h)])  # held among the first k
    best = 0.0
    for k in range(min_trials, len(x)):
        if x[k] > x[k - 1] and below[k] <= max_rate * k:
            best = float(x[k])
    return best


class LearnGripperLengthStage(Stage):
    """How long a gripper vector must be seen for its cosine to mean what the rule says (beyond
    the paper): a gripper pointing along the line of sight is seen short, its palm and hand
    centres close in (u, v, d), and a cosine between so short a vector and o is noise.  From the
    agent's own grasps that reached their target, the longest length below which they (almost)
    never held; a grasp with ``gripper_length_from`` then leaves shorter candidates out."""

    needs_world = False
    params: LearnGripperLengthParams

    def __init__(self, params: LearnGripperLengthParams):
        super().__init__(params)
        if not params.from_stages:
            raise ValueError("from_stages is empty; allowed: one or more finished grasp stages (left out: every "
                             "earlier objects stage with skill: practice, and there is none)")

    def run(self, ctx: StageContext) -> dict:
        p = self.params
        recs = [r for s in p.from_stages for r in artifacts.trials_of(ctx, s)]
        lengths, held = gripper_lengths(ctx.artifacts.graph, recs)
        if not len(lengths):
            raise LookupError(f"learn_gripper_length: no grasp of {', '.join(p.from_stages)} bumped its target "
                              "at a node with a view; allowed: finished grasp stages with such grasps")
        shortest = shortest_worth(lengths, held, p.max_rate, p.min_trials)
        short = lengths < shortest
        edges = np.arange(0.0, 14.0, 1.0)
        bins = [{"from": float(a), "to": float(b), "trials": int(m.sum()), "held": int(held[m].sum())}
                for a, b in zip(edges, [*edges[1:], np.inf]) if (m := (lengths >= a) & (lengths < b)).any()]
        return {"grasps": int(len(lengths)), "held": int(held.sum()),
                "min_gripper_length": round(shortest, 3), "shorter": int(short.sum()),
                "shorter_held": int(held[short].sum()), "longer_held_rate": round(float(held[~short].mean()), 4)
                if (~short).any() else None, "bins": bins,
                "learned": {"min_gripper_length": shortest}}

    def report(self, run_dir, name, summary, records):
        from ppsframework.plugins.stages.reach_figures import pyplot, save_figure

        plt = pyplot()
        fig, ax = plt.subplots(figsize=(6, 3.4))
        b = summary["bins"]
        x = [r["from"] for r in b]
        ax.bar(x, [r["held"] / r["trials"] for r in b], width=0.9, align="edge", color="tab:green")
        for xi, r in zip(x, b):
            ax.text(xi + 0.45, 0.02, str(r["trials"]), ha="center", fontsize=7)
        ax.axvline(summary["min_gripper_length"], color="k", ls="--", label="shortest kept")
        ax.set_xlabel("|g_f| seen at the final node, (u, v, d) px (numbers: grasps)")
        ax.set_ylabel("held (the agent's verdict)")
        ax.set_ylim(0, 1)
        ax.legend(fontsize=8)
        ax.set_title(f"{name}: the grasps that reached their target")
        rel = save_figure(fig, run_dir, f"{name}_lengths")
        return [f"## {name}: the shortest gripper vector worth choosing", "",
                f"Of {summary['grasps']} grasps that bumped their target, {summary['shorter']} ended at a node "
                f"whose gripper vector was seen shorter than {summary['min_gripper_length']} px; they held "
                f"{summary['shorter_held']} times"
                + (f" (the longer: {summary['longer_held_rate']:.0%})." if summary["longer_held_rate"] is not None else "."),
                "",
                f"![held by gripper length]({rel})", ""]


def make_learn_gripper_length(params: LearnGripperLengthParams) -> LearnGripperLengthStage:
    """The agent's grasps, by the length of the gripper vector seen at their final node -> the
    shortest worth choosing."""
    return LearnGripperLengthStage(params)


def make_practice_objects(params: PracticeObjectsParams) -> PracticeObjectsStage:
    """Practice, and wrist sweeps where it failed, on each of several objects -> wrist examples
    keyed by the target's major axis."""
    return PracticeObjectsStage(params)


def make_grasp_objects(params: GraspObjectsParams) -> GraspObjectsStage:
    """The learned grasp on other objects (scenes of one object), unchanged -> a generalisation table."""
    return GraspObjectsStage(params)


@dataclass
class ReachObjectsParams(ReachParams):
    selection: str = "nearest"
    jacobian: bool = True
    push: bool = True
    intersection_from: Optional[str] = artifact_ref("intersection")
    selection_from: Optional[str] = artifact_ref("selection")
    push_from: Optional[str] = artifact_ref("push", when="push")
    objects: list[str] = field(default_factory=lambda: list(OBJECTS))
    """Scenes of ``conf/scene/``, one object each, as for ``grasp_objects``."""
    placements: str = placement_stream("eval")
    """Unseen placements: the eval stream (never used for learning)."""
    trials: int = bounded(40, ge=1)
    """Trials per object."""


class ReachObjectsStage(Stage):
    """The learned Reach skill (by default the final one: nearest candidate, Jacobian
    correction, push-through), unchanged, on each object of ``objects`` on unseen placements.
    Its summary's ``generalisation`` table gives per object the trials, the agent's bumps (at
    the final node and anywhere) and the ground truth's."""

    def __init__(self, params: ReachObjectsParams):
        super().__init__(params)
        check_reach(params)
        if params.n_blocks != 1:
            raise ValueError(f"n_blocks = {params.n_blocks}; allowed: 1 (each scene is one object)")
        self._scenes = object_scenes(params.objects)

    def run(self, ctx: StageContext) -> dict:
        p = self.params
        learned = reach_learned(ctx, p)
        make = reach_tree_factory(p)
        write_tree(make(), ctx.run_dir / "trees", ctx.name)
        for_each_object(ctx, self._scenes, p.trials, p.placements,
                        lambda first, places, scene, name: run_trials(
                            ctx, places, make, learned, p, first=first, extra=lambda _i: {"object": name},
                            scene=scene))
        return self.summarise(ctx.records.records)

    def summarise(self, records: list[dict]) -> dict:
        table = {name: {"trials": len(recs), "bump_final": int(sum(r.observed.bump_final for r in recs)),
                        "bump": int(sum(r.observed.bump_any for r in recs)),
                        "true_bump": int(sum(r.truth.bump for r in recs))}
                 for name, recs in object_rows(self.params.objects, records).items()}
        total = {k: sum(row[k] for row in table.values()) for k in ("trials", "bump_final", "bump", "true_bump")}
        return {**total, "objects": len(table), "placements": self.params.placements, "generalisation": table}

    def report(self, run_dir, name, summary, records):
        rel, lines = object_table(run_dir, name, summary, "reach", ["bump at the final node", "bump anywhere (truth)"],
                                  lambda row, n: [f"{row['bump_final'] / n:.0%}",
                                                  f"{row['bump'] / n:.0%} ({row['true_bump'] / n:.0%})"])
        return lines + ["", f"![bump by object]({rel})", ""]


def make_reach_objects(params: ReachObjectsParams) -> ReachObjectsStage:
    """The learned reach on other objects (scenes of one object), unchanged -> a generalisation table."""
    return ReachObjectsStage(params)


@hookimpl
def pps_register_stages(registry) -> None:
    registry.add("objects", make_reach_objects, params=ReachObjectsParams, variant=("skill", "reach"))
    registry.add("objects", make_grasp_objects, params=GraspObjectsParams, variant=("skill", "grasp"))
    registry.add("objects", make_practice_objects, params=PracticeObjectsParams, variant=("skill", "practice"),
                 produces=("wrist_examples", "approaches_by_shape", "object_grasps"),
                 produces_when={"approaches_by_shape": "cosines"})
    registry.add("learn_gripper_length", make_learn_gripper_length, params=LearnGripperLengthParams,
                 produces=("min_gripper_length",))

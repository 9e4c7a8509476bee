"""What stages hand to later stages, in one place.

* :data:`ARTIFACTS`: the artifact types the built-in stages produce and consume: what each is,
  whether it is the producer's trial records (read by the consumer itself) and whether it
  accumulates (a consumer gathers every producer's).
* :func:`artifact_ref` / :func:`learned_ref`: the params field that names a producer; left out,
  :func:`wire_artifacts` wires it when the curriculum is planned, and :func:`wiring_lines` says how.
* :class:`Artifacts`: a run's checkpoints (what each finished stage learned, its summary) and
  graph; :func:`records_of` / :func:`trials_of`: a stage's records.
* :func:`learned_artifacts`: the one way a stage reads what its params are wired to.
"""
from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ppsframework.graph import PPSGraph
from ppsframework.learning import TwoClusters
from ppsframework.records import TrialRecord, read_records, trial_records
from ppsframework.rundir import checkpoint_path


@dataclass(frozen=True)
class ArtifactType:
    doc: str
    records: bool = False
    """The producer's trial records, not a value it learned: the consumer reads them itself."""
    gathers: bool = False
    """A consumer takes every earlier producer's, in order (a list of stages)."""


#: The built-in artifact types.  A plugin's stage may produce a type not listed (a value it
#: learned, taken from the latest producer).
ARTIFACTS: dict[str, ArtifactType] = {
    "bump_detector": ArtifactType("the IOU boundary between the rare and the usual cluster (observe_bumps)"),
    "intersection": ArtifactType("the candidate criterion and its fallbacks (learn_intersection)"),
    "selection": ArtifactType("the centre feature that picks the final node (learn_nearest)"),
    "push": ArtifactType("the push-through length (sweep choice push)"),
    "speed": ArtifactType("the pace among obstacles (sweep choice pace)"),
    "obstacles": ArtifactType("the intersections with an obstacle a plan keeps off (learn_obstacles)"),
    "aperture": ArtifactType("the aperture of the final reaches (sweep choice aperture)"),
    "approach": ArtifactType("the cosine rule C(g_f, o), the pre-shape length, the tie-break (learn_cosine, "
                             "sweep choice approach)"),
    "approaches_by_shape": ArtifactType("a cosine per object seen, with its major axis (objects skill practice "
                                        "with cosines)"),
    "min_gripper_length": ArtifactType("the shortest gripper vector worth choosing (learn_gripper_length)"),
    "fine_tune": ArtifactType("the final-motion limit, stop on the reflex, the aim offset (sweep choice fine_tune)"),
    "wrist_examples": ArtifactType("poses with the wrist roll that grasped there (sweep choice wrist, objects "
                                   "skill practice, trials skill grasp with share_examples)", gathers=True),
    "grasp_trials": ArtifactType("a grasp stage's trials, which a wrist sweep repeats (trials skill grasp, "
                                 "sweep choice approach)", records=True),
    "graph": ArtifactType("the nodes a babble added, in order (babble seeding plain, focused, approach)",
                          records=True, gathers=True),
    "object_grasps": ArtifactType("the grasps of a practice on objects (objects skill practice)", records=True,
                                  gathers=True),
}


def artifact_ref(artifact: str, *, when: str = "", gather: bool | None = None, records: bool | None = None):
    """A field naming the stage whose learned ``artifact`` (a type: ``approach``, ``aperture``,
    ...) this stage uses.  Left out (None), the curriculum wires it: the latest earlier stage
    whose type produces one (none if no earlier stage does; with ``when``, only while that
    boolean field of the params is true).  "" is none; a stage's name, that stage (which must
    produce one).  ``pps-run --validate`` prints the wiring.

    With ``gather`` the artifact accumulates (``wrist_examples``): the field is a list, and left
    out it is every earlier producer, in the curriculum's order; [] is none.  With ``records`` the
    artifact is the producer's trial records (``grasp_trials``), which the stage reads itself;
    any earlier stage may be named for it."""
    known = ARTIFACTS.get(artifact)
    gather = known.gathers if gather is None and known else bool(gather)
    records = known.records if records is None and known else bool(records)
    return field(default=None, metadata={"stage_ref": True, "artifact": artifact, "when": when,
                                         "gather": gather, "records": records})


def learned_ref():
    """A field naming, for each artifact type, the stage it comes from ({type: stage}, a list
    for a gathered type): left out (None), every learned type an earlier stage produced, from
    the latest producer (every producer, for a gathered type).  The tree stage's ``learned_from``:
    a tree's leaves take what they need."""
    return field(default=None, metadata={"stage_ref": True, "artifact": "*", "when": "",
                                         "gather": False, "records": False})


def wire_artifacts(params: Any, produced: list[tuple[str, tuple[str, ...]]]) -> tuple[Any, dict]:
    """``params`` with each ``artifact_ref`` field left out (None) set to the latest stage of
    ``produced`` (the earlier stages, in order, with the artifact types each produces) that
    produces its type, or "" when none does (or its ``when`` field is false); a stage named by
    hand must produce the type.  Returns the params and the wiring (:attr:`PlannedStage.wiring`)."""
    if not dataclasses.is_dataclass(params):
        return params, {}
    kinds = dict(produced)
    changes, wiring = {}, {}
    for f in dataclasses.fields(params):
        artifact = f.metadata.get("artifact")
        if not artifact:
            continue
        value = getattr(params, f.name)
        if artifact == "*":
            if value is None:
                value = changes[f.name] = everything_learned(produced)
            for kind, src in value.items():
                wiring[f"{f.name}.{kind}"] = (kind, " + ".join(src) if isinstance(src, list) else src,
                                              "wired" if f.name in changes else "named")
            continue
        producers = [name for name, types in produced if artifact in types]
        gather = f.metadata.get("gather", False)
        if value is None:
            wanted = not f.metadata["when"] or bool(getattr(params, f.metadata["when"]))
            if gather:
                value = changes[f.name] = list(producers) if wanted else []
            else:
                value = changes[f.name] = producers[-1] if producers and wanted else ""
            how = "wired"
        else:
            how = "named"
            for one in ([] if f.metadata.get("records") else value if gather else [value]):
                if one in kinds and kinds[one] and artifact not in kinds[one]:
                    which = f": {one!r}" if gather else ","
                    raise ValueError(f"params.{f.name} = {value!r}{which} which produces no {artifact} (it "
                                     f"produces {', '.join(kinds[one])}); allowed: "
                                     f"{', '.join(producers) or 'none: no earlier stage produces one'}")
        if value:
            wiring[f.name] = (artifact, " + ".join(value) if gather else value, how)
    return (dataclasses.replace(params, **changes) if changes else params), wiring


def wiring_lines(planned: list) -> list[str]:
    """What each stage takes from which earlier stage: ``  grasp_wrist: approach <- compare_tie_breaks,
    wrist_examples <- wrist_search (named)``; a stage named by hand is marked so."""
    lines = ["wiring (artifact <- the stage it comes from; the latest earlier producer unless named):"]
    for p in planned:
        if p.wiring:
            parts = [f"{art} <- {src}" + (" (named)" if how == "named" else "")
                     for art, src, how in p.wiring.values()]
            lines.append(f"  {p.name}: {', '.join(parts)}")
    return lines if len(lines) > 1 else []


def everything_learned(produced: list[tuple[str, tuple[str, ...]]]) -> dict:
    """{type: the latest producer} of every learned (not records) artifact type of ``produced``,
    every producer in order for a gathered type (:func:`learned_ref`)."""
    out: dict = {}
    for name, types in produced:
        for kind in types:
            known = ARTIFACTS.get(kind)
            if known and known.records:
                continue
            if known and known.gathers:
                out.setdefault(kind, []).append(name)
            else:
                out[kind] = name
    return out


class Artifacts:
    """What stages hand to later stages: the graph file and the learned choices."""

    def __init__(self, run_dir: Path):
        self.run_dir = run_dir
        self._graph: PPSGraph | None = None

    @property
    def graph_path(self) -> Path:
        return self.run_dir / "graph.npz"

    @property
    def graph(self) -> PPSGraph:
        if self._graph is None:
            self._graph = PPSGraph.load(self.graph_path)
            self._graph.swept_cache = self.run_dir / "cache" / "swept_tiles.npz"
        return self._graph

    def save_graph(self, graph: PPSGraph) -> None:
        graph.save(self.graph_path)
        self._graph = graph

    def learned(self, stage: str) -> dict:
        return self._checkpoint(stage, "what it learned").get("learned", {})

    def summary(self, stage: str) -> dict:
        return self._checkpoint(stage, "its summary").get("summary", {})

    def skipped(self, stage: str) -> str | None:
        """Why a finished stage was not run (a round of practice not begun), or None."""
        return self.summary(stage).get("skipped")

    def _checkpoint(self, stage: str, what: str) -> dict:
        path = checkpoint_path(self.run_dir, stage)
        if not path.exists():
            raise LookupError(f"stage {stage!r} has not finished in {self.run_dir}; {what} is not available")
        return json.loads(path.read_text())


#: The keys of a stage's ``learned`` dict an artifact type is read from, where they are not the
#: type itself (``fine_tune``: the choices the fine-tuning learned, each only where it learned one).
ARTIFACT_KEYS = {"fine_tune": ("final_motion_limit", "target_offset", "stop_on_reflex")}


def learned_choices(ctx, sources: dict[str, Any], axes: bool = False) -> dict:
    """The artifacts finished stages learned: ``sources`` {artifact type: stage}, "" none (a list
    of stages for a gathered type: :func:`wrist_examples`, with ``axes`` as it says); the bump
    detector as a :class:`~ppsframework.learning.TwoClusters`."""
    out = {}
    for key, stage in sources.items():
        if not stage:
            continue
        if isinstance(stage, (list, tuple)):
            out[key] = wrist_examples(ctx, list(stage), axes)
            continue
        data = ctx.artifacts.learned(stage)
        if key in ARTIFACT_KEYS:
            out.update({k: data[k] for k in ARTIFACT_KEYS[key] if k in data})
        elif key == "bump_detector":
            out[key] = TwoClusters.from_dict(data["bump_detector"])
        elif key in data:
            out[key] = data[key]
        else:
            raise LookupError(f"stage {stage!r} learned no {key!r} (it learned: {', '.join(data) or 'nothing'})")
    return out


def learned_artifacts(ctx, params) -> dict:
    """Every artifact a stage's params are wired to (their ``artifact_ref`` fields, in order), read
    by :func:`learned_choices` (a gathered one, ``wrist_examples``, with each target's axis where
    the params weigh it: ``wrist_by_shape``): the one way a stage gathers what earlier stages
    learned."""
    return learned_choices(ctx, {f.metadata["artifact"]: getattr(params, f.name) or ""
                                 for f in dataclasses.fields(params)
                                 if f.metadata.get("artifact") and not f.metadata.get("records")},
                           axes=bool(getattr(params, "wrist_by_shape", 0)))


def with_target_axes(ctx, stage: str, examples: list[dict]) -> list[dict]:
    """``stage``'s wrist examples, each with the target's major axis o as the agent saw it on the
    example's placement: an example that has none (a sweep learned before examples kept it) takes
    it from the sweep's own records of its source trial."""
    if all(e.get("o") is not None for e in examples):
        return list(examples)
    seen = {r["source_trial"]: r["target"]["o"] for r in records_of(ctx, stage)
            if r.get("source_trial") is not None and r.get("target")}
    return [e if e.get("o") is not None or e.get("source_trial") not in seen
            else {**e, "o": seen[e["source_trial"]]} for e in examples]


def wrist_examples(ctx, stages: list[str], axes: bool = False) -> list[dict]:
    """The wrist examples that finished ``stages`` give, in order (``wrist_from``): a wrist
    sweep's (what it learned; with ``axes``, each with the target's axis, see
    :func:`with_target_axes`), a grasp stage's successes (the agent's verdict) otherwise."""
    out: list[dict] = []
    for stage in stages:
        if ctx.artifacts.skipped(stage):
            continue
        swept = ctx.artifacts.learned(stage).get("wrist_examples")
        if swept is not None:
            out += with_target_axes(ctx, stage, swept) if axes else list(swept)
            continue
        for r in trials_of(ctx, stage):
            out += new_example(r, ctx.agent.info.wrist_joint)
    return out


def new_example(rec: TrialRecord, wrist_joint: int = -1) -> list[dict]:
    """A grasp as a new wrist example (the paper: new successes are new example grasps)."""
    if not rec.observed.grasp:
        return []
    q = rec.plan.get("q_corrected")
    if q is None:
        return []
    wrist = rec.plan.get("wrist", q[wrist_joint])
    axis = (rec.target or {}).get("o")  # the target's major axis as seen (a choice by shape)
    return [{"q": q, "wrist": float(wrist), **({"o": axis} if axis is not None else {})}]


def trials_of(ctx, stage: str) -> list[TrialRecord]:
    """The trial records of a finished (or running) trial stage of this run, typed."""
    return trial_records(records_of(ctx, stage))


def records_of(ctx, stage: str) -> list[dict]:
    """The records of a finished (or running) stage of this run; an error when there are none."""
    recs = read_records(ctx.run_dir / "records" / f"{stage}.jsonl")
    if not recs:
        raise LookupError(f"no records of stage {stage!r} in {ctx.run_dir}")
    return recs

"""Shared machinery of trial stages: the skill's services, placements, records of objects."""
from __future__ import annotations

import dataclasses

import numpy as np

from ppsframework.actions.services import Services, WatchParams
from ppsframework.body import Placement
from ppsframework.curriculum import StageContext
from ppsframework.features import Situation
from ppsframework.learning import TwoClusters
from ppsframework.records import TrialRecord, decode_rep, read_records, trial_records
from ppsframework.representation import ObjectRep

PLACEMENT_STREAMS = {"train": 1001, "test": 1002, "eval": 1003, "practice": 1004, "practice2": 1005,
                     "practice3": 1006, "practice4": 1007, "practice5": 1008, "practice6": 1009,
                     "practice7": 1010}
"""The seed's placement streams: the paper's 40 training and 40 test placements, "eval",
further unseen placements for estimates tighter than 40 trials give, and "practice" to
"practice7", fresh placements the agent may learn on after training, a round each (beyond the
paper)."""


def placements(ctx: StageContext, kind: str, n: int, n_blocks: int) -> list[Placement]:
    """The first ``n`` of the seed's fixed placements of stream ``kind`` (the same in every
    stage), none of them among the first ``n`` of another stream."""
    if kind not in PLACEMENT_STREAMS:
        raise ValueError(f"placements {kind!r}; allowed: {', '.join(PLACEMENT_STREAMS)}")
    rng = np.random.default_rng([ctx.seed, PLACEMENT_STREAMS[kind]])
    out = ctx.world.random_placements(rng, n, n_blocks)
    others = {p.xy for other, stream in PLACEMENT_STREAMS.items() if other != kind
              for p in ctx.world.random_placements(np.random.default_rng([ctx.seed, stream]), n, n_blocks)}
    if any(p.xy in others for p in out) or len({p.xy for p in out}) != len(out):
        raise RuntimeError(f"the {kind} placements are not distinct from the other streams'")
    return out


#: The keys of a stage's ``learned`` dict an artifact type is read from, where they are not the
#: type itself (``fine_tune``: the choices the fine-tuning learned, each only where it learned one).
ARTIFACT_KEYS = {"fine_tune": ("final_motion_limit", "target_offset", "stop_on_reflex")}


def learned_choices(ctx: StageContext, sources: dict[str, str]) -> dict:
    """The artifacts finished stages learned: ``sources`` {artifact type: stage}, "" none; the
    bump detector as a :class:`~ppsframework.learning.TwoClusters`."""
    out = {}
    for key, stage in sources.items():
        if not stage:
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


def learned_artifacts(ctx: StageContext, params) -> dict:
    """Every artifact a stage's params are wired to (their ``artifact_ref`` fields, in order), read
    by :func:`learned_choices`, a gathered one (``wrist_examples``) by :func:`wrist_examples`: the
    one way a stage gathers what earlier stages learned."""
    fields = [f for f in dataclasses.fields(params) if f.metadata.get("artifact") and not f.metadata.get("records")]
    out = learned_choices(ctx, {f.metadata["artifact"]: getattr(params, f.name) or ""
                                for f in fields if not f.metadata.get("gather")})
    for f in fields:
        if f.metadata.get("gather") and getattr(params, f.name):
            out[f.metadata["artifact"]] = wrist_examples(ctx, getattr(params, f.name),
                                                         axes=bool(getattr(params, "wrist_by_shape", 0)))
    return out


def with_target_axes(ctx: StageContext, stage: str, examples: list[dict]) -> list[dict]:
    """``stage``'s wrist examples, each with the target's major axis o as the agent saw it on the
    example's placement: an example that has none (a sweep learned before examples kept it) takes
    it from the sweep's own records of its source trial."""
    if all(e.get("o") is not None for e in examples):
        return list(examples)
    seen = {r["source_trial"]: r["target"]["o"] for r in records_of(ctx, stage)
            if r.get("source_trial") is not None and r.get("target")}
    return [e if e.get("o") is not None or e.get("source_trial") not in seen
            else {**e, "o": seen[e["source_trial"]]} for e in examples]


def wrist_examples(ctx: StageContext, stages: list[str], axes: bool = False) -> list[dict]:
    """The wrist examples that finished ``stages`` give, in order (``wrist_from``): a wrist
    sweep's (what it learned; with ``axes``, each with the target's axis, see
    :func:`with_target_axes`), a grasp stage's successes (the agent's verdict) otherwise."""
    out: list[dict] = []
    for stage in stages:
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




def services(ctx: StageContext, trial: int, learned: dict, watch: WatchParams,
             aperture: float = 1.0, retries: int = 12, stop_on_reflex: bool | None = None) -> Services:
    """What a trial's tree may use.  ``stop_on_reflex`` None (nothing learned about it yet)
    lets the arm carry on after the reflex closes the fingers, as the paper's agent did until
    its fine-tuning taught it to stop; ``fine_tune`` learns the value the later stages use."""
    from ppsframework.features import FEATURE_KINDS, features_of_kind

    feats = {}
    for kind in FEATURE_KINDS:
        feats.update(features_of_kind(ctx.plugins, kind))
    return Services(ctx.agent, ctx.artifacts.graph, ctx.perception, feats, learned,
                    ctx.rng(trial), watch, aperture, retries,
                    False if stop_on_reflex is None else bool(stop_on_reflex))


def situation_from_record(graph, r: dict, predecessor: np.ndarray) -> Situation:
    """The situation of an object as a record holds it (:func:`~ppsframework.records.encode_rep`)."""
    o = decode_rep(ObjectRep, r, graph.image_shape)
    return Situation(o.mask, o.d_range, o.centre, predecessor)


def stop_node(rec: dict) -> int:
    """The node where the forward motion stopped (waypoint k is path node k + 1)."""
    path, k = rec["plan"]["path"], rec["forward"]["stopped_at"]
    return int(path[min(k + 1, len(path) - 1)]) if k >= 0 else int(path[0])


def truth_of_blocks(gt) -> dict:
    return {b.name: {"displaced": b.displaced, "displacement_mm": 1000 * b.displacement_m,
                     "rotation_deg": b.rotation_deg, "on_table": b.on_table, "held": b.held,
                     "position": b.position} for b in gt.blocks}


def trials_of(ctx: StageContext, stage: str) -> list[TrialRecord]:
    """The trial records of a finished (or running) trial stage of this run, typed."""
    return trial_records(records_of(ctx, stage))


def records_of(ctx: StageContext, stage: str) -> list[dict]:
    """The records of a finished (or running) stage of this run; an error when there are none."""
    recs = read_records(ctx.run_dir / "records" / f"{stage}.jsonl")
    if not recs:
        raise LookupError(f"no records of stage {stage!r} in {ctx.run_dir}")
    return recs

"""Shared machinery of trial stages: the skill's services, placements, records of objects."""
from __future__ import annotations

import numpy as np

from ppsframework.actions.services import Services, WatchParams
from ppsframework.body import Placement
from ppsframework.curriculum import StageContext
from ppsframework.features import Situation
from ppsframework.records import decode_rep
from ppsframework.representation import ObjectRep

def placements(ctx: StageContext, kind: str, n: int, n_blocks: int) -> list[Placement]:
    """The first ``n`` of the seed's fixed placements of stream ``kind`` (the same in every
    stage), none of them among the first ``n`` of another stream."""
    streams = ctx.streams
    if kind not in streams:
        raise ValueError(f"placements {kind!r}; allowed: {', '.join(streams) or 'none: the config has no placements'}")
    rng = np.random.default_rng([ctx.seed, streams[kind]])
    out = ctx.world.random_placements(rng, n, n_blocks)
    others = {p.xy for other, stream in streams.items() if other != kind
              for p in ctx.world.random_placements(np.random.default_rng([ctx.seed, stream]), n, n_blocks)}
    if any(p.xy in others for p in out) or len({p.xy for p in out}) != len(out):
        raise RuntimeError(f"the {kind} placements are not distinct from the other streams'")
    return out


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

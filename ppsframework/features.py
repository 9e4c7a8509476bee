"""Feature functions: score every PPS-graph node against a situation in one vectorised pass.

A learning stage evaluates every registered feature of the kind it needs, so an installed plugin
takes part with no code change.  Kinds:

``intersection``  ``f(graph, situation) -> int array``: per node, the group
                  ``2 * (mask intersects) + (depth intersects)`` (0 = neither ... 3 = both) of
                  some hand mask b against the target t.
``centre``        ``f(graph, situation) -> float array``: per node, a distance between the
                  palm centre and the target centre; "f holds" when it is below a threshold k.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ppsframework.graph import PPSGraph

GROUP_NAMES = {3: "mask and depth", 2: "mask only", 1: "depth only", 0: "neither"}
FEATURE_KINDS = ("intersection", "centre")


@dataclass
class Situation:
    """What the agent sees of a target and how each node would be reached.

    target_mask, target_depth, target_centre: t, D(t), c^t from the home percept.
    predecessor: per node, the node before it on the shortest path from home (-1 for home or
        unreachable): the penultimate node n_p if that node were chosen as n_f.
    """

    target_mask: np.ndarray
    target_depth: np.ndarray
    target_centre: np.ndarray
    predecessor: np.ndarray | None = None
    extra: dict = field(default_factory=dict)

    @classmethod
    def from_object(cls, graph: PPSGraph, obj) -> "Situation":
        return cls(obj.mask, np.asarray(obj.d_range, float), np.asarray(obj.centre, float),
                   graph.predecessors())


class FeatureFunction:
    """Base class for feature plugins: set ``kind`` and implement ``__call__``."""

    kind: str = ""
    description: str = ""

    def __call__(self, graph: PPSGraph, situation: Situation) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError


def features_of_kind(plugins, kind: str) -> dict[str, FeatureFunction]:
    """Every registered feature of ``kind``, by name."""
    if kind not in FEATURE_KINDS:
        raise ValueError(f"unknown feature kind {kind!r}; allowed: {', '.join(FEATURE_KINDS)}")
    reg = plugins.registry("feature")
    return {e.name: e.obj for e in reg.entries() if getattr(e.obj, "kind", None) == kind}

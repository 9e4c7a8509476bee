"""Centre-distance features f_u, f_v, f_d, f_c: |Δu|, |Δv|, |Δd| and ||c^t - c^p_f||."""
from __future__ import annotations

import numpy as np

from ppsframework.features import FeatureFunction, Situation
from ppsframework.graph import PPSGraph
from ppsframework.hookspecs import hookimpl


class CentreDistance(FeatureFunction):
    kind = "centre"

    def __init__(self, dims: tuple[int, ...], description: str):
        self.dims = dims
        self.description = description

    def __call__(self, graph: PPSGraph, s: Situation) -> np.ndarray:
        return graph.centre_distances(s.target_centre, self.dims)


@hookimpl
def pps_register_features(registry) -> None:
    registry.add("f_u", CentreDistance((0,), "|u^t - u^p_f|"), doc="|Δu| between palm and target centres")
    registry.add("f_v", CentreDistance((1,), "|v^t - v^p_f|"), doc="|Δv| between palm and target centres")
    registry.add("f_d", CentreDistance((2,), "|d^t - d^p_f|"), doc="|Δd| between palm and target centres")
    registry.add("f_c", CentreDistance((0, 1, 2), "||c^t - c^p_f||"), doc="distance between palm and target centres")

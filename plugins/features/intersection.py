"""Intersection features: for b in {p_f, h_f, s_pf}, the group of (b ∩ t, D(b) ∩ D(t))."""
from __future__ import annotations

import numpy as np

from ppsframework.features import FeatureFunction, Situation
from ppsframework.graph import PPSGraph, depth_overlaps
from ppsframework.hookspecs import hookimpl


class NodeMaskIntersection(FeatureFunction):
    """b = the final node's palm (p_f) or hand (h_f) mask."""

    kind = "intersection"

    def __init__(self, which: str):
        self.which = which
        self.description = f"{'p' if which == 'palm' else 'h'}_f against t"

    def __call__(self, graph: PPSGraph, s: Situation) -> np.ndarray:
        ranges = graph.d_palm if self.which == "palm" else graph.d_hand
        depth = depth_overlaps(ranges, s.target_depth) & graph.has_view
        mask = graph.mask_intersects(s.target_mask, self.which)
        return 2 * mask.astype(int) + depth.astype(int)


class SweptIntersection(FeatureFunction):
    """b = s_pf, the swept mask of the final edge (from the node's predecessor on the path)."""

    kind = "intersection"
    description = "s_pf against t"

    def __call__(self, graph: PPSGraph, s: Situation) -> np.ndarray:
        out = np.zeros(graph.n_nodes, int)
        pred = s.predecessor
        nodes = np.nonzero((pred >= 0) & graph.has_view)[0]
        if len(nodes) == 0:
            return out
        adj = graph.adjacency()
        edges = np.asarray(adj[pred[nodes], nodes]).ravel() - 1
        ok = edges >= 0
        nodes, edges = nodes[ok], edges[ok]
        depth = graph.swept_intersects(s.target_mask, s.target_depth, edges, need_mask=False)
        mask = graph.swept_intersects(s.target_mask, s.target_depth, edges, need_depth=False)
        out[nodes] = 2 * mask.astype(int) + depth.astype(int)
        return out


@hookimpl
def pps_register_features(registry) -> None:
    registry.add("p_f", NodeMaskIntersection("palm"), doc="palm mask and depth range of n_f vs the target")
    registry.add("h_f", NodeMaskIntersection("hand"), doc="hand mask and depth range of n_f vs the target")
    registry.add("s_pf", SweptIntersection(), doc="swept mask of the final edge vs the target")

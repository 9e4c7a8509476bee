"""The plugin module ppsframework loads through the entry point: one feature, one leaf, one stage."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import py_trees
from py_trees.common import Status

from ppsframework.actions import behaviours as b
from ppsframework.actions.behaviours import leaf_classes
from ppsframework.actions.tree_xml import load_tree
from ppsframework.config import bounded
from ppsframework.curriculum import Stage
from ppsframework.features import FeatureFunction
from ppsframework.hookspecs import hookimpl
from ppsframework.plugins.stages.reach import ReachParams
from ppsframework.artifacts import learned_artifacts
from ppsframework.plugins.stages.trials import placements, run_trials, summarise_trials


class DepthGap(FeatureFunction):
    """|d^t - d^p_f|: how far the palm centre is from the target centre in depth alone."""

    kind = "centre"

    def __call__(self, graph, situation):
        return graph.centre_distances(situation.target_centre, (2,))


class WaypointBudget(b.Leaf):
    """A monitor: RUNNING while the running motion has passed fewer than ``waypoints``
    waypoints, then SUCCESS (in a parallel beside the motion, that preempts it: the arm stops
    where it is and the motion's record says ``stopped_by: preempted``)."""

    reads = ("motion",)

    def __init__(self, name: str = "WaypointBudget", waypoints: int = 20, **kwargs):
        super().__init__(name, **kwargs)
        self.waypoints = waypoints

    def update(self) -> Status:
        motion = self.get("motion") if self.has("motion") else None
        if motion is not None and not motion.done and motion.reached + 1 >= self.waypoints:
            self.feedback_message = f"{self.waypoints} waypoints passed: enough"
            return Status.SUCCESS
        return Status.RUNNING


#: The skill, as a BehaviorTree.CPP file beside this module.
CAREFUL_REACH = Path(__file__).resolve().parent / "careful_reach.xml"


def create_careful_reach(budget: int = 20) -> py_trees.behaviour.Behaviour:
    """The careful reach of ``careful_reach.xml`` with its forward motion's waypoint ``budget``."""
    return load_tree(CAREFUL_REACH, {**leaf_classes(), "WaypointBudget": WaypointBudget},
                     arguments={"budget": budget})


@dataclass
class CarefulReachParams(ReachParams):
    selection: str = "nearest"
    jacobian: bool = True
    budget: int = bounded(20, ge=1)
    """Waypoints the forward motion may pass before the monitor stops it."""


class CarefulReach(Stage):
    """Reach with the careful tree on the training (or test) placements."""

    def run(self, ctx):
        from functools import partial

        p = self.params
        learned = learned_artifacts(ctx, p)  # what its *_from fields are wired to
        run_trials(ctx, placements(ctx, p.placements, p.trials, 1), partial(create_careful_reach, p.budget),
                   learned, p)
        return summarise_trials(ctx.records.records)


@hookimpl
def pps_register_features(registry):
    registry.add("f_depth_gap", DepthGap())


@hookimpl
def pps_register_leaves(registry):
    registry.add("WaypointBudget", WaypointBudget)


@hookimpl
def pps_register_stages(registry):
    registry.add("careful_reach", CarefulReach, params=CarefulReachParams)

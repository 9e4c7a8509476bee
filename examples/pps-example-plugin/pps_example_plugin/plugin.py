"""The plugin module ppsframework loads through the entry point: one feature, one stage."""
from __future__ import annotations

from dataclasses import dataclass

import py_trees

from actions import behaviours as b
from actions.trees import act_and_classify
from ppsframework.curriculum import Stage
from ppsframework.features import FeatureFunction
from ppsframework.hookspecs import hookimpl
from plugins.stages.reach import ReachParams
from plugins.stages.trials import learned_choices, placements, run_trials


class DepthGap(FeatureFunction):
    """|d^t - d^p_f|: how far the palm centre is from the target centre in depth alone."""

    kind = "centre"

    def __call__(self, graph, situation):
        return graph.centre_distances(situation.target_centre, (2,))


def create_careful_reach() -> py_trees.behaviour.Behaviour:
    """The nearest candidate, corrected by the local Jacobian, and no retries after an occlusion."""
    root = py_trees.composites.Sequence("CarefulReach", memory=True)
    root.add_children([b.ObserveScene("ObserveScene"), b.SelectTarget("SelectTarget"),
                       b.SelectCandidates("SelectCandidates"),
                       b.ChooseFinalNode("ChooseByFeature", mode="feature"),
                       b.CorrectWithJacobian("CorrectWithJacobian"),
                       b.PlanPath("PlanPath", avoid_target=True), *act_and_classify(retries=0)])
    return root


@dataclass
class CarefulReachParams(ReachParams):
    selection: str = "nearest"
    jacobian: bool = True


class CarefulReach(Stage):
    """Reach with the careful tree on the training (or test) placements."""

    def run(self, ctx):
        p = self.params
        learned = learned_choices(ctx, {"bump_detector": p.detector_from,
                                        "intersection": p.intersection_from,
                                        "selection": p.selection_from})
        run_trials(ctx, placements(ctx, p.placements, p.trials, 1), create_careful_reach, learned, p)
        recs = ctx.records.records
        seen = sum(bool(r["observed"]["bump_final"]) for r in recs)
        true = sum(bool(r["truth"]["bump"]) for r in recs)
        return {"trials": len(recs), "observed_bump_final": seen, "true_bump": true,
                "reliability_final": seen / len(recs), "reliability_true": true / len(recs)}


@hookimpl
def pps_register_features(registry):
    registry.add("f_depth_gap", DepthGap())


@hookimpl
def pps_register_stages(registry):
    registry.add("careful_reach", CarefulReach, params=CarefulReachParams)

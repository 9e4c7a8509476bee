"""Learning what keeps a motion off obstacles (learn_obstacles, issue 21): the rule from
P(bump | group), the stage over records, the leaves that use the rule, and trials among several
blocks recording what the agent saw of the obstacles."""
from __future__ import annotations

import json

import numpy as np
import py_trees
import pytest

from ppsframework.choices import DEFAULT_OBSTACLE_RULE, LearnedChoices, ObstacleRule
from ppsframework.learning import TwoClusters
from ppsframework.plugin_manager import build_plugin_manager
from ppsframework.records import Observed, RecordLog, TrialRecord, Truth, encode_mask, write_json_atomic
from ppsframework.representation import ObjectRep
from tests.test_graph import linear_graph
from tests.test_learning import _ctx
from tests.test_trees import ScriptedAgent, _services, _write_blackboard


def test_groups_above_the_rate_of_motions_that_met_nothing_are_excluded():
    from ppsframework.plugins.stages.obstacles import exclusion_rule

    table = {0: {"trials": 10, "bumps": 1, "p": 0.1}, 1: {"trials": 20, "bumps": 1, "p": 0.05},
             2: {"trials": 10, "bumps": 4, "p": 0.4}, 3: {"trials": 2, "bumps": 2, "p": 1.0}}
    rule = exclusion_rule(table, min_trials=3)
    # depth only (5%) is below neither's 10%: kept; mask only is above: excluded; mask and depth
    # has too few examples to be judged: excluded, and given up first
    assert rule["exclude"] == [3, 2] and rule["base_rate"] == 0.1
    assert rule["names"] == ["mask and depth", "mask only"]
    # with too few motions that met nothing, the lowest judged rate is the base
    no_base = {0: {"trials": 1, "bumps": 0, "p": 0.0}, 1: {"trials": 9, "bumps": 1, "p": 1 / 9},
               2: {"trials": 9, "bumps": 3, "p": 1 / 3}, 3: {"trials": 9, "bumps": 6, "p": 2 / 3}}
    assert exclusion_rule(no_base, min_trials=3)["exclude"] == [2, 3], "the less bump-prone given up first"


def test_an_obstacle_rule_is_checked_and_read_from_its_checkpoint_form():
    with pytest.raises(ValueError, match=r"exclude = \[0, 3\]; allowed: groups 1, 2, 3"):
        ObstacleRule((0, 3))
    learned = LearnedChoices.from_dict({"obstacles": {"exclude": [2, 3], "names": ["mask only", "mask and depth"]}})
    assert learned.obstacles == ObstacleRule((2, 3), ("mask only", "mask and depth"))
    assert LearnedChoices.from_dict({}).obstacles is None and DEFAULT_OBSTACLE_RULE.exclude == (3,)


def _obstacle_records(tmp_path, graph, n=30):
    """Reaches among obstacles: in even trials the obstacle is where the final node puts the
    hand (met in mask and depth) and is seen bumped; in odd ones it is out of the hand's depth
    and far from the path in the image, and stays."""
    rng = np.random.default_rng(3)
    log = RecordLog(tmp_path / "records" / "reach_among_blocks.jsonl")
    target = {"label": "green", "mask": encode_mask(graph.palm.get(0)), "d_range": [0.0, 1.0],
              "centre": [80.0, 60.0, 2.0], "o": [0, 0, 0]}
    seen = [i for i in range(10, graph.n_nodes) if graph.hand.get(i).any()]
    for i in range(n):
        nf = int(rng.choice(seen))
        path = graph.shortest_path(nf)
        met = i % 2 == 0
        mask = graph.hand.get(nf) if met else np.zeros(graph.image_shape, bool)
        obstacle = {"label": "cyan", "mask": encode_mask(mask),
                    "d_range": [-100.0, 100.0] if met else [1e6, 1e6 + 1], "centre": [0, 0, 0], "o": [0, 0, 0]}
        rec = TrialRecord(i, [[0.6, 0.2], [0.5, 0.3]], 1.0, "SUCCESS", None, {"final_node": nf, "path": path},
                          None, target, {"stopped_at": len(path) - 2}, None,
                          Observed(bump_any=True, ious={"green": 0.1, "cyan": 0.1 if met else 1.0}),
                          Truth(bump=True), extra={"obstacles": [obstacle]})
        log.append(rec.to_json())
    log.close()
    write_json_atomic(tmp_path / "checkpoints" / "observe_bumps.json",
                      {"learned": {"bump_detector": TwoClusters(0.5, 20, 100, 0.1, 1.0).as_dict()}})


def test_learn_obstacles_tables_the_records_and_keeps_plans_off_what_bumped(tmp_path):
    from ppsframework.plugins.stages.obstacles import LearnObstaclesParams, LearnObstaclesStage

    graph, _ = linear_graph(200, seed=5)
    _obstacle_records(tmp_path, graph)
    out = LearnObstaclesStage(LearnObstaclesParams(detector_from="observe_bumps")).run(_ctx(tmp_path, build_plugin_manager(), graph))
    assert out["trials"] == 30 and out["examples"] == 30 and out["obstacle_bumps"] == 15
    assert out["table"]["mask and depth"] == {"trials": 15, "bumps": 15, "p": 1.0}
    assert out["table"]["neither"] == {"trials": 15, "bumps": 0, "p": 0.0}
    # mask only and depth only were never seen: nothing says they are safe, so they are left out
    # too, and given up before mask and depth
    assert out["learned"]["obstacles"]["exclude"] == [1, 2, 3]
    assert ObstacleRule(tuple(out["learned"]["obstacles"]["exclude"]))


def test_learn_obstacles_refuses_records_without_obstacles(tmp_path):
    from ppsframework.plugins.stages.obstacles import LearnObstaclesParams, LearnObstaclesStage

    graph, _ = linear_graph(50, seed=5)
    log = RecordLog(tmp_path / "records" / "reach_among_blocks.jsonl")
    log.append(TrialRecord(0, [[0.6, 0.2]], 1.0, "SUCCESS", None, {"final_node": 3, "path": [0, 1, 2, 3]}, None,
                           None, {"stopped_at": 2}, None, Observed(ious={}), Truth()).to_json())
    log.close()
    write_json_atomic(tmp_path / "checkpoints" / "observe_bumps.json",
                      {"learned": {"bump_detector": TwoClusters(0.5, 20, 100, 0.1, 1.0).as_dict()}})
    with pytest.raises(LookupError, match="hold no obstacles .*n_blocks > 1"):
        LearnObstaclesStage(LearnObstaclesParams(detector_from="observe_bumps")).run(_ctx(tmp_path, build_plugin_manager(), graph))


def test_a_learned_rule_decides_which_candidates_and_edges_keep_off():
    """Mask only excluded: a candidate whose hand covers the obstacle in the image goes even
    though their depth ranges are apart, which the default rule (mask and depth) keeps; the
    plan's levels name the groups and give mask only up first."""
    import ppsframework.actions.behaviours as b

    graph, _ = linear_graph(300, seed=7)
    cand = np.arange(40)
    target = ObjectRep("green", graph.hand.get(30), np.array([-100.0, 100.0]), np.zeros(3), np.zeros(3))
    apart = ObjectRep("cyan", graph.hand.get(5) | graph.hand.get(6), np.array([1e6, 1e6 + 1]), np.zeros(3),
                      np.zeros(3))
    kept = {}
    for name, learned in (("default", {}), ("mask only", {"obstacles": {"exclude": [2, 3]}})):
        _write_blackboard({"candidates": cand, "target": target, "objects": {"green": target, "cyan": apart}})
        leaf = b.AvoidObstacles("AvoidObstacles")
        leaf.setup(services=_services(ScriptedAgent(), graph, learned))
        leaf.tick_once()
        kept[name] = set(py_trees.blackboard.Blackboard.storage[b.NS + "candidates"].tolist())
    assert kept["default"] == set(cand.tolist())
    assert {5, 6}.isdisjoint(kept["mask only"]) and kept["mask only"] < kept["default"]
    far = 100
    _write_blackboard({"final_node": far, "plan": {}, "obstacles": [apart]})
    plan = b.PlanPath("PlanPath", avoid_obstacles=True)
    plan.setup(services=_services(ScriptedAgent(), graph, {"obstacles": {"exclude": [2, 3]}}))
    plan.tick_once()
    out = py_trees.blackboard.Blackboard.storage[b.NS + "plan"]
    mask_met = graph.swept_intersects(apart.mask, apart.d_range, need_depth=False)
    assert out["obstacle_edges"] == int(mask_met.sum()) > 0
    round_it = graph.shortest_path(far, exclude_edges=np.nonzero(mask_met)[0])
    if round_it is not None:
        assert out["path"] == round_it and out["edges_excluded"] == "obstacles (mask only, mask and depth)"
    else:  # no way round the mask: mask and depth alone (nothing, here: depths apart), then none
        assert out["edges_excluded"] == "obstacles (mask and depth)"


def test_obstacles_from_without_avoiding_is_refused():
    for kind, extra in (("reach", {"selection": "nearest", "intersection_from": "learn_intersection",
                                    "selection_from": "learn_nearest"}),
                        ("grasp", {"approach_from": "compare_tie_breaks"})):
        with pytest.raises(ValueError, match="obstacles_from needs avoid_obstacles: true"):
            build_plugin_manager().create("stage", "trials", {"skill": kind, **extra, "obstacles_from": "learn_obstacles"})


@pytest.mark.slow
def test_among_blocks_the_records_hold_the_obstacles_and_a_rule_is_learned_and_used(tiny_run, tmp_path):
    """Appended to a finished tiny run: reaches among three blocks record the two blocks that
    are not the target as the agent saw them, learn_obstacles learns from them, and a grasp
    avoiding by that rule counts the obstacles it moved; a sweep of paces keeps one and a reach
    goes at it."""
    from tests.conftest import appended_to_tiny_run

    d = tmp_path / "run"
    among = {"n_blocks": 3, "target": "green", "trials": 2}
    reach_choices = {"intersection_from": "learn_intersection", "selection_from": "learn_nearest"}
    run = appended_to_tiny_run(tiny_run, d, {
        "reach_among": {"type": "trials", "params": {"skill": "reach",
            "selection": "nearest", "jacobian": True, "placements": "practice", "intersection_from": "learn_intersection",
            "selection_from": "learn_nearest", **among}},
        "learn_obstacles": {"type": "learn_obstacles", "params": {"from_stage": "reach_among", "min_trials": 1}},
        "grasp_among": {"type": "trials", "params": {"skill": "grasp",
            "approach": "cosine", "preshape": True, "wrist": True, "offset": True, "placements": "eval",
            "keep_learning": False, "avoid_obstacles": True, "obstacles_from": "learn_obstacles",
            "aperture_from": "aperture_sweep", "approach_from": "compare_tie_breaks", "wrist_from": ["wrist_search"],
            "fine_from": "fine_tune", **among}},
        "sweep": {"type": "sweep", "params": {"choice": "pace",
            "placements": "practice2", "values": [1.0, 0.5], "avoid_obstacles": True, "obstacles_from": "learn_obstacles",
            **reach_choices, **among, "trials": 1}},
        "paced": {"type": "trials", "params": {"skill": "reach",
            "selection": "nearest", "jacobian": True, "placements": "eval", "avoid_obstacles": True,
            "obstacles_from": "learn_obstacles", "speed_from": "sweep", **reach_choices, **among, "trials": 1}}})
    out = run()
    recs = [json.loads(x) for x in (d / "records" / "reach_among.jsonl").read_text().splitlines()]
    for r in recs:
        labels = [o["label"] for o in r["obstacles"]]
        assert sorted(labels) == ["cyan", "purple"] and r["target"]["label"] == "green"
        assert len(r["placement"]) == 3
    learned = out["stages"]["learn_obstacles"]
    assert learned["examples"] == 2 * len(recs)
    assert sum(row["trials"] for row in learned["table"].values()) == learned["examples"]
    grasp = out["stages"]["grasp_among"]
    assert grasp["method"].endswith("AvoidObstacles") and "obstacle_moved" in grasp
    grecs = [json.loads(x) for x in (d / "records" / "grasp_among.jsonl").read_text().splitlines()]
    assert all("obstacle_edges" in r["plan"] for r in grecs if r["plan"].get("path"))
    # the pace: one reach at each, the kept one in the sweep's summary and used by the next reach
    sweep, paced = out["stages"]["sweep"], out["stages"]["paced"]
    srecs = [json.loads(x) for x in (d / "records" / "sweep.jsonl").read_text().splitlines()]
    assert [r["speed"] for r in srecs] == [1.0, 0.5]
    assert set(sweep["per_speed"]) == {"1.0", "0.5"} and sweep["speed"] in (1.0, 0.5)
    for row in sweep["per_speed"].values():
        assert row["clean_bump_seen"] <= row["observed_bump_final"] and "obstacle_moved" in row
    assert paced["speed"] == sweep["speed"] and "obstacle_moved" in paced
    one_block = [json.loads(x) for x in (d / "records" / "grasp_test.jsonl").read_text().splitlines()]
    assert all("obstacles" not in r for r in one_block), "a one-object trial records no obstacles"


# ---------------------------------------------------------------------------- the pace among obstacles
class PacedAgent(ScriptedAgent):
    """A scripted agent that takes a pace and remembers the one each motion was given."""

    def __init__(self):
        super().__init__()
        self.speeds = []

    def start_motion(self, waypoints, aperture, percepts=False, record=False, speed=1.0):
        self.speeds.append(speed)
        return super().start_motion(waypoints, aperture, percepts, record)


def test_a_learned_pace_reaches_every_motion_and_none_learned_passes_none():
    from ppsframework.actions.trees import create_reach_tree, run_tree

    graph, _ = linear_graph(300, seed=7)
    detector = TwoClusters(0.5, 5, 100, 0.0, 1.0)
    agent = PacedAgent()
    run_tree(create_reach_tree("random"), _services(agent, graph, {"bump_detector": detector, "speed": 0.4}))
    assert len(agent.speeds) == len(agent.calls) >= 2 and set(agent.speeds) == {0.4}, "out and back"
    assert LearnedChoices.from_dict({"speed": 0.4}).speed == 0.4 and LearnedChoices.from_dict({}).speed is None
    # nothing learned: the leaves pass no pace, so a body without the keyword still works
    plain = ScriptedAgent()
    out = run_tree(create_reach_tree("random"), _services(plain, graph, {"bump_detector": detector}))
    assert out["status"] == "SUCCESS" and len(plain.calls) >= 2


def test_the_pace_kept_is_the_one_seen_to_bump_the_target_cleanly_most_the_first_on_ties():
    from ppsframework.plugins.stages.reach import best_pace

    table = {"1.0": {"clean_bump_seen": 30}, "0.7": {"clean_bump_seen": 34}, "0.4": {"clean_bump_seen": 34}}
    assert best_pace(table, [1.0, 0.7, 0.4]) == 0.7
    assert best_pace(table, [0.4, 0.7, 1.0]) == 0.4
    assert best_pace({"1.0": {"clean_bump_seen": 2}, "0.5": {"clean_bump_seen": 1}}, [1.0, 0.5]) == 1.0


def test_the_obstacles_seen_bumped_are_those_whose_iou_the_detector_calls_rare():
    from ppsframework.plugins.stages.obstacles import obstacles_seen_bumped

    detector = TwoClusters(0.5, 5, 100, 0.0, 1.0)
    rec = {"observed": {"ious": {"green": 0.1, "cyan": 0.2, "purple": 0.95}},
           "obstacles": [{"label": "cyan"}, {"label": "purple"}]}
    assert obstacles_seen_bumped(rec, detector) == ["cyan"]
    assert obstacles_seen_bumped({"observed": {"ious": {"green": 0.1}}}, detector) == [], "one object: none"


@pytest.mark.parametrize("params, match", [
    ({"values": []}, r"values = \[\]; allowed: a non-empty list"),
    ({"values": [1.0, 0.0]}, r"allowed: a non-empty list of distinct fractions > 0 and <= 1"),
    ({"values": [1.5]}, r"values = \[1.5\]"),
    ({"values": [0.4, 0.4]}, r"distinct"),
    ({"speed_from": "speed_sweep"}, r"speed_from must be empty"),
    ({"intersection_from": ""}, r"needs intersection_from"),
])
def test_a_speed_sweep_refuses_bad_params_before_any_trial(params, match):
    base = {"intersection_from": "learn_intersection", "selection_from": "learn_nearest"}
    with pytest.raises(ValueError, match=match):
        build_plugin_manager().create("stage", "sweep", {"choice": "pace", **base, **params})

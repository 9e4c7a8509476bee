"""Skills as behaviour trees, ticked with a scripted agent (no simulator)."""
from __future__ import annotations

import numpy as np
import py_trees
import pytest

from ppsframework.actions.services import Services
from ppsframework.actions.trees import create_explore_tree, create_reach_tree, run_tree, write_tree
from ppsframework.body import BodyInfo, Motion
from ppsframework.learning import TwoClusters
from ppsframework.representation import ObjectRep
from ppsframework.senses import Senses
from tests.test_graph import SHAPE, linear_graph


class ScriptedAgent:
    """Occludes the block at given forward waypoints; moves it at another."""

    def __init__(self, occlude_at=(), bump_at=None):
        self.info = BodyInfo("scripted", tuple(f"j{k}" for k in range(7)),
                             np.tile([-9.0, 9.0], (7, 1)), np.zeros(7), (160, 120))
        self.occlude_at, self.bump_at = set(occlude_at), bump_at
        self.moved = False
        self.mask = np.zeros(SHAPE, bool)
        self.mask[50:60, 70:76] = True
        self.calls = []

    def _senses(self, occluded=False):
        rgb = np.zeros((*SHAPE, 3), np.uint8)
        if occluded:
            rgb[self.mask] = 200
        return Senses(np.zeros(7), 1.0, rgb, np.ones(SHAPE, np.float32), False)

    def senses(self):
        return self._senses()

    reflex_stops_arm = True

    def start_motion(self, waypoints, aperture, percepts=False, record=False):
        forward = percepts and not record  # the forward pass watches; the return records
        self.calls.append(("forward" if forward else "back", len(waypoints)))
        self.occluded = False

        def events():
            for i in range(len(waypoints)):
                if forward and i == self.bump_at:
                    self.moved = True
                self.occluded = forward and (i in self.occlude_at or i == self.bump_at)
                yield "waypoint", i

        return Motion(events(), senses=lambda: self._senses(self.occluded), hold=lambda: None,
                      rest=lambda: np.zeros(7), percepts=percepts, record=record)


class ScriptedPerception:
    def __init__(self, agent):
        self.agent = agent

    def hand(self, senses):
        return None

    def objects(self, senses):
        m = np.roll(self.agent.mask, 30, axis=1) if self.agent.moved else self.agent.mask
        return [ObjectRep("green", m, np.array([1.9, 2.1]), np.array([72.5, 54.5, 2.0]), np.zeros(3))]


def _services(agent, graph, learned=None, seed=0):
    from ppsframework.features import FEATURE_KINDS, features_of_kind
    from ppsframework.plugin_manager import build_plugin_manager

    plugins = build_plugin_manager()
    feats = {k: v for kind in FEATURE_KINDS for k, v in features_of_kind(plugins, kind).items()}
    return Services(agent, graph, ScriptedPerception(agent), feats, learned or {},
                    np.random.default_rng(seed))


@pytest.fixture(scope="module")
def graph():
    g, _ = linear_graph(300, seed=7)
    return g




def test_explore_stops_at_a_change_returns_and_compares(graph):
    agent = ScriptedAgent(occlude_at={2})
    root = create_explore_tree()
    out = run_tree(root, _services(agent, graph, seed=3))
    assert root.status == py_trees.common.Status.SUCCESS
    fwd = out["forward"]
    assert fwd["waypoints"] > 3, "seed 3 picks a final node 4+ waypoints away"
    assert fwd["stopped_at"] == 2 and fwd["change_at"] == 2 and not fwd["reached_final"]
    assert agent.calls[1] == ("back", 4), "retraces path[3], path[2], path[1], home"
    assert out["outcome"]["ious"] == {"green": 1.0}


def test_occlusion_is_retried_and_a_later_bump_is_seen_at_the_final_node(graph):
    detector = TwoClusters(0.5, 5, 100, 0.0, 1.0)
    services = _services(ScriptedAgent(), graph, {"bump_detector": detector})
    # find the random final node this seed picks, so the script knows the final waypoint
    probe = run_tree(create_reach_tree("random"), services)
    last = probe["forward"]["waypoints"] - 1
    assert last >= 2, "the seeded final node needs a path of 3+ waypoints"
    agent = ScriptedAgent(occlude_at={0}, bump_at=last)
    root = create_reach_tree("random")
    out = run_tree(root, _services(agent, graph, {"bump_detector": detector}))
    assert out["forward"]["passes"] == 2 and out["forward"]["reached_final"]
    assert out["result"]["bump_any"] and out["result"]["bump_final"] and out["result"]["iou"] == 0.0
    assert out["result"]["outcome"] == "bump", "no reflex: a bump, not a Palmar bump"
    assert [c[0] for c in agent.calls] == ["forward", "back", "forward", "back"]
    # the tick trace shows the retry: NeedsRetry said yes once, the resumed pass and the second
    # return ran, each node's statuses in the ticks it ran
    trace = {name: (depth, statuses) for depth, name, statuses in out["trace"]["nodes"]}
    assert out["trace"]["nodes"][0][:2] == [0, root.name]
    assert trace["NeedsRetry"][1].startswith("S") and trace["ResumeForward"][1].endswith("S")
    assert trace["ReturnHomeAgain"][1].endswith("S") and trace["ObserveOutcomeAgain"][1] == "S"
    assert trace["ResumeForward"][0] > trace["RetryIfOccluded"][0] > 0
    ticks = sum(int(run.split("*")[1]) if "*" in run else 1 for run in trace[root.name][1].split(","))
    assert ticks == out["trace"]["ticks"]  # the root ran in every tick
    probe_trace = {name for _, name, _ in probe["trace"]["nodes"]}
    assert "ResumeForward" not in probe_trace  # without an occlusion the retry never ran


def test_a_miss_is_a_miss(graph):
    detector = TwoClusters(0.5, 5, 100, 0.0, 1.0)
    out = run_tree(create_reach_tree("random"), _services(ScriptedAgent(), graph, {"bump_detector": detector}))
    assert out["result"] == {"bump_any": False, "bump_final": False, "iou": 1.0, "palmar_bump": False,
                             "grasp": False, "outcome": "miss"}


def test_candidates_tree_uses_the_learned_criterion_and_falls_back(graph):
    agent = ScriptedAgent()
    detector = TwoClusters(0.5, 5, 100, 0.0, 1.0)
    learned = {"bump_detector": detector,
               "intersection": {"feature": "p_f", "order": [3, 1, None]},
               "selection": {"feature": "f_c"}}
    root = create_reach_tree("nearest", jacobian=True)
    out = run_tree(root, _services(agent, graph, learned))
    assert out["status"] == "SUCCESS"
    assert out["candidate_group"]["level"] in (0, 1, 2)
    nf = out["final_node"]
    assert nf in set(out["candidates"].tolist())
    d = graph.centre_distances(np.array([72.5, 54.5, 2.0]))
    assert d[nf] == d[out["candidates"]].min(), "the nearest candidate by the learned feature"
    assert "q_corrected" in out["plan"]


def test_leaves_need_their_services():
    root = create_explore_tree()
    tree = py_trees.trees.BehaviourTree(root)
    with pytest.raises(KeyError, match="setup needs services"):
        tree.setup()


def test_unknown_selection_is_rejected():
    with pytest.raises(ValueError, match="allowed: random, candidates, nearest"):
        create_reach_tree("closest")


def test_trees_are_written_as_text_and_dot(tmp_path):
    write_tree(create_reach_tree("nearest", jacobian=True), tmp_path, "reach")
    assert "CorrectWithJacobian" in (tmp_path / "reach.txt").read_text()
    assert (tmp_path / "reach.dot").read_text().startswith(("digraph", "strict digraph"))


class GraspingAgent(ScriptedAgent):
    """The reflex fires during the final motion and the block then moves with the hand."""

    def __init__(self, graph):
        super().__init__()
        self.graph = graph
        self.held = False

    def start_motion(self, waypoints, aperture, percepts=False, record=False):
        forward = percepts and not record
        self.calls.append(("forward" if forward else "back", len(waypoints)))
        self.q = np.zeros(7)

        def events():
            for i, q in enumerate(waypoints):
                if forward and i == len(waypoints) - 1:  # the beam breaks on the final motion
                    self.moved = self.held = True
                    yield "reflex", i
                self.q = np.asarray(q, float)
                yield "waypoint", i

        def senses():
            if forward:
                return self._senses()
            return Senses(self.q, 0.3, np.zeros((*SHAPE, 3), np.uint8), np.ones(SHAPE, np.float32), True)

        return Motion(events(), senses=senses, hold=lambda: None, rest=lambda: self.q,
                      percepts=percepts, record=record)


def _node_at(graph, senses) -> int:
    """The graph node whose joint angles are nearest the arm's in ``senses``."""
    return int(np.argmin(np.linalg.norm(graph.q - senses.q, axis=1)))


class GraspingPerception(ScriptedPerception):
    def objects(self, senses):
        if not self.agent.held:
            return super().objects(senses)
        g = self.agent.graph
        n = _node_at(g, senses)
        return [ObjectRep("green", g.hand.get(n), g.d_hand[n].astype(float), g.c_hand[n].astype(float), np.zeros(3))]


def _grasp_trial(graph, perception_class) -> dict:
    """A random-node reach by the grasping agent, seen through ``perception_class``."""
    agent = GraspingAgent(graph)
    services = _services(agent, graph, {"bump_detector": TwoClusters(0.5, 5, 100, 0.0, 1.0)})
    services.perception = perception_class(agent)
    return run_tree(create_reach_tree("random"), services)


def test_a_palmar_bump_that_carries_the_block_home_is_a_grasp(graph):
    out = _grasp_trial(graph, GraspingPerception)
    assert out["forward"]["reflex"] and out["forward"]["reached_final"]
    assert out["grasp_check"]["held"] and all(out["grasp_check"]["per_node"])
    assert out["result"]["outcome"] == "grasp" and out["result"]["bump_final"]


class DroppingPerception(GraspingPerception):
    """The block moves with the hand, but is gone (dropped) by the time the hand is home."""

    def objects(self, senses):
        home = self.agent.graph.q[self.agent.graph.home]
        if self.agent.held and np.allclose(senses.q, home):
            return []
        return super().objects(senses)


def test_a_palmar_bump_that_drops_the_block_is_not_a_grasp(graph):
    out = _grasp_trial(graph, DroppingPerception)
    assert out["result"]["palmar_bump"] and not out["grasp_check"]["held"]
    assert out["grasp_check"]["per_node"][-1] is False and all(out["grasp_check"]["per_node"][:-1])
    assert out["result"]["outcome"] == "palmar_bump"


class HidingPerception(GraspingPerception):
    """The block moves with the hand, hidden by the arm at the second node of the return."""

    def __init__(self, agent):
        super().__init__(agent)
        self.back_calls = 0

    def objects(self, senses):
        if self.agent.held:
            self.back_calls += 1
            if self.back_calls == 2:
                return self.at_the_second_node(senses)
        return super().objects(senses)

    def at_the_second_node(self, senses):
        return []


def _two_pixels(rep: ObjectRep) -> ObjectRep:
    """``rep`` with all but two pixels of its mask hidden."""
    ys, xs = np.nonzero(rep.mask)
    part = np.zeros_like(rep.mask)
    part[ys[:2], xs[:2]] = True
    return ObjectRep(rep.label, part, rep.d_range, rep.centre, rep.o)


def test_a_block_hidden_on_the_way_home_but_with_the_hand_at_home_is_a_grasp(graph):
    out = _grasp_trial(graph, HidingPerception)
    check = out["grasp_check"]
    assert "target not seen" in check["why"] and check["why"][-1] == "with the hand"
    assert check["held"] and not check["held_strict"], "no evidence is not evidence of a drop"
    assert out["result"]["outcome"] == "grasp"


class LeftBehindPerception(GraspingPerception):
    """Seen apart from the hand on the way (left on the table), then with the hand at home."""

    def objects(self, senses):
        home = self.agent.graph.q[self.agent.graph.home]
        if self.agent.held and not np.allclose(senses.q, home):
            return ScriptedPerception.objects(self, senses)
        return super().objects(senses)


def test_a_block_seen_apart_from_the_hand_on_the_way_is_not_a_grasp(graph):
    out = _grasp_trial(graph, LeftBehindPerception)
    assert "mask apart" in out["grasp_check"]["why"] or "depth apart" in out["grasp_check"]["why"]
    assert not out["grasp_check"]["held"] and out["result"]["outcome"] == "palmar_bump"


class PeepingPerception(HidingPerception):
    """The block moves with the hand; at the second node of the return only a corner of it
    shows past the arm, off the stored hand mask."""

    def at_the_second_node(self, senses):
        return [_two_pixels(ScriptedPerception.objects(self, senses)[0])]


def test_a_corner_of_the_carried_block_seen_off_the_hand_is_no_evidence_of_a_drop(graph):
    out = _grasp_trial(graph, PeepingPerception)
    check = out["grasp_check"]
    peeped = check["target_px"].index(2)
    assert check["why"][peeped] == "target mostly hidden"
    assert check["held"] and out["result"]["outcome"] == "grasp"


class HalfHiddenAtHomePerception(GraspingPerception):
    """The block comes home with the hand, mostly hidden by the closed fingers: two pixels of
    it show, inside the stored hand mask."""

    def objects(self, senses):
        out = super().objects(senses)
        home = self.agent.graph.q[self.agent.graph.home]
        if self.agent.held and np.allclose(senses.q, home):
            return [_two_pixels(out[0])]
        return out


def test_a_sliver_of_the_block_that_meets_the_hand_at_home_is_with_the_hand(graph):
    out = _grasp_trial(graph, HalfHiddenAtHomePerception)
    check = out["grasp_check"]
    assert check["target_px"][-1] == 2 and check["why"][-1] == "with the hand"
    assert check["held"] and out["result"]["outcome"] == "grasp"


def _write_blackboard(values: dict) -> None:
    """Put ``values`` on the trial's blackboard, as the leaves before a leaf under test would."""
    from ppsframework.actions.behaviours import NS

    setter = py_trees.blackboard.Client(name="test")
    for key, value in values.items():
        setter.register_key(key=NS + key, access=py_trees.common.Access.WRITE)
        setter.set(NS + key, value)


class _Choice:
    """``ChooseByCosine`` of ``actions/skills/common.xml`` (its filters and choosers), set up and
    ticked as one leaf is."""

    def __init__(self, **kwargs):
        from ppsframework.actions.trees import load_skill

        self.root = load_skill("common.xml", kwargs, tree_id="ChooseByCosine")

    def setup(self, services):
        for node in self.root.iterate():
            node.setup(services=services) if hasattr(node, "services") else node.setup()

    def tick_once(self):
        self.root.tick_once()


def test_grasp_tree_factory_options():
    from ppsframework.actions.trees import create_grasp_tree

    names = [n.name for n in create_grasp_tree("cosine", preshape=True, wrist=True, offset=True).iterate()]
    for leaf in ("ChooseByCosine", "LimitFinalMotion", "DropShortGrippers", "ChooseLongestG", "ChooseCosine",
                 "OffsetTarget", "CorrectWithJacobian", "WristFromExamples", "Preshape", "CheckGrasp", "Classify"):
        assert leaf in names
    plain = [n.name for n in create_grasp_tree("nearest", preshape=False).iterate()]
    assert "Preshape" not in plain and "ChooseByFeature" in plain
    with pytest.raises(ValueError, match="allowed: cosine, nearest"):
        create_grasp_tree("sideways")


@pytest.mark.parametrize("level", [0, 1])
def test_final_node_by_learned_feature_and_nearest_in_a_fallback_group(graph, level):
    # two candidates: `near` sits on the target but for its row; `level_v` shares the target's
    # row (|dv| = 0) but is far off in u.  In the learned group the learned feature (f_v)
    # chooses `level_v`; in a fallback group the node nearest in (u, v, d) wins.
    import ppsframework.actions.behaviours as b
    from ppsframework.features import Situation

    c = graph.c_palm.astype(float)
    pairs = [(i, j) for i in range(0, 300, 7) for j in range(0, 300, 11)
             if abs(c[j, 0] - c[i, 0]) > 3 * abs(c[j, 1] - c[i, 1]) + 5]
    near, level_v = pairs[0]
    target = c[near].copy()
    target[1] = c[level_v, 1]
    _write_blackboard({"candidates": np.array([near, level_v]), "candidate_group": {"level": level},
                       "situation": Situation(np.zeros(SHAPE, bool), np.array([1.9, 2.1]), target,
                                              np.full(graph.n_nodes, -1))})
    leaf = b.ChooseFinalNode(mode="feature")
    leaf.setup(services=_services(ScriptedAgent(), graph, {"selection": {"feature": "f_v"}}))
    leaf.tick_once()
    chosen = py_trees.blackboard.Blackboard.storage[b.NS + "final_node"]
    assert chosen == (level_v if level == 0 else near)


@pytest.mark.parametrize("push", [0.0, 0.5])
def test_push_through_carries_the_final_motion_on_past_the_target_centre(graph, push):
    """PushThrough moves q*_f on along the final motion (from the palm at the path's last node
    before it towards the target) by push x the target's major-axis length; on the linear graph
    the palm is predicted exactly there.  No push: q*_f unchanged."""
    import ppsframework.actions.behaviours as b

    py_trees.blackboard.Blackboard.storage.clear()
    c = graph.c_palm.astype(float)
    before, nf = 3, 40
    target = ObjectRep("green", np.zeros(SHAPE, bool), np.array([1.9, 2.1]), c[nf] + [1.0, -1.0, 0.0],
                       np.array([0.0, -12.0, 0.0]))
    q_final = graph.translated_q(graph.q[nf], target.centre - c[nf])
    _write_blackboard({"path": [0, before, nf], "q_final": q_final, "target": target, "plan": {}})
    leaf = b.PushThrough("PushThrough")
    leaf.setup(services=_services(ScriptedAgent(), graph, {"push": push}))
    leaf.tick_once()
    q = py_trees.blackboard.Blackboard.storage[b.NS + "q_final"]
    plan = py_trees.blackboard.Blackboard.storage[b.NS + "plan"]
    if push == 0.0:
        assert np.array_equal(q, q_final) and "push_px" not in plan
        return
    assert plan["push_px"] == pytest.approx(6.0)  # half the 12-px major axis
    way = target.centre - c[before]
    expected = target.centre + 6.0 * way / np.linalg.norm(way)
    _, A = linear_graph(300, seed=7)  # the fixture's graph: c = (80, 60, 2) + q A
    assert np.array([80, 60, 2.0]) + q @ A == pytest.approx(expected, abs=0.05)


class BesideTheHandPerception(HidingPerception):
    """The block moves with the hand; at the second node of the return it is seen ``gap``
    pixels to the right of the node's stored hand mask (a 10 x 4 bar, enough of it to count)."""

    gap = 2

    def at_the_second_node(self, senses):
        g = self.agent.graph
        n = _node_at(g, senses)
        ys, xs = np.nonzero(g.hand.get(n))
        y, x = ys[np.argmax(xs)], xs.max()
        bar = np.zeros(SHAPE, bool)
        bar[y - 5:y + 5, x + self.gap:x + self.gap + 4] = True
        return [ObjectRep("green", bar, g.d_hand[n].astype(float), g.c_hand[n].astype(float), np.zeros(3))]


@pytest.mark.parametrize("gap, held", [(1, True), (2, True), (3, False), (6, False)])
def test_a_block_within_touch_px_of_the_stored_hand_is_with_it(graph, gap, held):
    """Within CheckGrasp.touch_px (2) of the stored hand mask the carried block is with the
    hand; further off it is apart, a drop.  The paper's strict rule wants a shared pixel."""
    import ppsframework.actions.behaviours as b

    cls = type("Beside", (BesideTheHandPerception,), {"gap": gap})
    out = _grasp_trial(graph, cls)
    check = out["grasp_check"]
    assert b.CheckGrasp.touch_px == 2
    beside = check["gap_px"].index(gap)
    assert all(x in (0, None) for k, x in enumerate(check["gap_px"]) if k != beside)
    assert check["why"][beside] == ("with the hand" if held else "mask apart")
    assert check["held"] is held and not check["held_strict"]
    assert out["result"]["outcome"] == ("grasp" if held else "palmar_bump")


def _three_candidates(graph):
    """A copy of ``graph`` whose nodes 10, 20 and 30 have set gripper vectors, a target whose
    axis points up the image and its situation: (graph, nodes, target, situation)."""
    import copy

    from ppsframework.features import Situation

    g = copy.copy(graph)
    g.g = graph.g.copy()
    nodes = np.array([10, 20, 30])
    g.g[nodes] = [[0.0, 3.0, 0.0], [2.0, 6.0, 0.0], [9.0, 2.0, 0.0]]
    target = ObjectRep("green", np.zeros(SHAPE, bool), np.array([1.9, 2.1]), g.c_palm[10].astype(float),
                       np.array([0.0, -10.0, 0.0]))
    situation = Situation(np.zeros(SHAPE, bool), np.array([1.9, 2.1]), target.centre, np.full(g.n_nodes, -1))
    return g, nodes, target, situation


@pytest.mark.parametrize("tie, band, chosen", [("cosine", None, 0), ("longest_g", 0.25, 1),
                                              ("longest_g", 0.01, 0)])
def test_the_learned_tie_break_picks_the_gripper_seen_longest_within_the_rules_band(graph, tie, band, chosen):
    # three candidates for a target whose axis points up the image: one exactly anti-parallel
    # but short, one a little off (C = -0.95) and twice as long, one longest but across the
    # axis (C = -0.21, outside the band).  Within a band narrower than the second's offset the
    # tie-break has only the first.
    import ppsframework.actions.behaviours as b

    g, nodes, target, situation = _three_candidates(graph)
    _write_blackboard({"candidates": nodes, "target": target, "situation": situation})
    approach = {"g_f~o": -1.0} if tie == "cosine" else {"g_f~o": -1.0, "tie_break": tie, "band": band}
    leaf = _Choice()
    leaf.setup(services=_services(ScriptedAgent(), g, {"approach": approach}))
    leaf.tick_once()
    plan = py_trees.blackboard.Blackboard.storage[b.NS + "plan"]
    assert py_trees.blackboard.Blackboard.storage[b.NS + "final_node"] == nodes[chosen]
    assert plan["tie_break"] == tie and np.isclose(plan["g_f_image_length"], np.hypot(*g.g[nodes[chosen], :2]))


@pytest.mark.parametrize("shortest, chosen", [(None, 10), (4.0, 20), (50.0, 10)])
def test_a_learned_shortest_gripper_leaves_the_shorter_candidates_out_while_a_longer_remains(graph, shortest, chosen):
    # node 10 is exactly anti-parallel to o but seen 3 px long; node 20 (C = -0.95) 6.3 px.
    # Learned 4 px, node 10 is left out; learned longer than every candidate, none is.
    import ppsframework.actions.behaviours as b

    g, nodes, target, situation = _three_candidates(graph)
    _write_blackboard({"candidates": nodes, "target": target, "situation": situation})
    learned = {"approach": {"g_f~o": -1.0}, **({"min_gripper_length": shortest} if shortest else {})}
    leaf = _Choice()
    leaf.setup(services=_services(ScriptedAgent(), g, learned))
    leaf.tick_once()
    plan = py_trees.blackboard.Blackboard.storage[b.NS + "plan"]
    assert py_trees.blackboard.Blackboard.storage[b.NS + "final_node"] == chosen
    assert plan.get("short_g_dropped") == {None: None, 4.0: 1, 50.0: 0}[shortest]


def test_near_examples_picks_the_candidate_in_the_band_whose_final_pose_a_success_had(graph):
    # the same three candidates; a past success at node 20's final pose (its pose corrected onto
    # this target, as an example's pose is the grasp's corrected one) with another wrist roll:
    # the candidate whose final pose is nearest it in every joint but the roll is node 20
    # (C = -0.95, in the band); with the success at node 30's (outside the band) the nearest in
    # the band goes instead
    import ppsframework.actions.behaviours as b

    g, nodes, target, situation = _three_candidates(graph)
    limits = ScriptedAgent().info.limits
    final = {n: b.corrected_pose(g, n, target.centre, limits) for n in (10, 20, 30)}
    assert not np.allclose(final[30], g.q[30]), "the correction moves node 30: the test compares final poses"
    for example_at, chosen in ((20, 20), (30, 20), (10, 10)):
        q = final[example_at].copy()
        q[-1] += 2.0  # the roll does not count
        _write_blackboard({"candidates": nodes, "target": target, "situation": situation})
        leaf = _Choice(near_examples=True)
        leaf.setup(services=_services(ScriptedAgent(), g, {"approach": {"g_f~o": -1.0},
                                                           "wrist_examples": [{"q": q.tolist(), "wrist": 0.5}]}))
        leaf.tick_once()
        plan = py_trees.blackboard.Blackboard.storage[b.NS + "plan"]
        assert py_trees.blackboard.Blackboard.storage[b.NS + "final_node"] == chosen, example_at
        assert plan["tie_break"] == "near_examples"
        d = np.linalg.norm(np.delete(final[chosen] - q, -1))
        assert np.isclose(plan["example_distance"], d)
        assert (d == 0) == (example_at == chosen)
    # a rule learned with a band wide enough for node 30 (|C + 1| = 0.79): the success's own pose
    _write_blackboard({"candidates": nodes, "target": target, "situation": situation})
    leaf = _Choice(near_examples=True)
    leaf.setup(services=_services(ScriptedAgent(), g, {"approach": {"g_f~o": -1.0, "tie_break": "cosine", "band": 0.8},
                                                       "wrist_examples": [{"q": final[30].tolist(), "wrist": 0.5}]}))
    leaf.tick_once()
    assert py_trees.blackboard.Blackboard.storage[b.NS + "final_node"] == 30
    # no examples yet: the learned choice (here the paper's)
    _write_blackboard({"candidates": nodes, "target": target, "situation": situation})
    leaf = _Choice(near_examples=True)
    leaf.setup(services=_services(ScriptedAgent(), g, {"approach": {"g_f~o": -1.0}}))
    leaf.tick_once()
    assert py_trees.blackboard.Blackboard.storage[b.NS + "plan"]["tie_break"] == "cosine"


def test_an_approach_along_a_learned_gripper_vector_takes_the_candidate_reaching_furthest_along_it(graph):
    """A learned ``along`` (the rule's or the shape's) replaces the cosine: of the three
    candidates, the one whose g_f projects longest on it, whatever C(g_f, o) it makes."""
    import ppsframework.actions.behaviours as b

    g, nodes, target, situation = _three_candidates(graph)
    # g_f: node 10 (0, 3, 0), node 20 (2, 6, 0), node 30 (9, 2, 0)
    for learned, chosen in (({"approach": {"g_f~o": -1.0, "along": [0.0, 1.0, 0.0]}}, 20),
                            ({"approach": {"g_f~o": -1.0, "along": [1.0, 0.0, 0.0]}}, 30),
                            ({"approach": {"g_f~o": -1.0, "along": [-1.0, 0.0, 0.0]}}, 10),
                            ({"approach": {"g_f~o": -1.0},
                              "approaches_by_shape": [{"name": "lying", "o": [0.0, -10.0, 0.0], "g_f~o": -1.0,
                                                       "along": [5.0, 0.0, 0.0]},
                                                      {"name": "upright", "o": [0.0, -10.0, 9.0], "g_f~o": -1.0}]},
                             30)):
        _write_blackboard({"candidates": nodes, "target": target, "situation": situation})
        leaf = _Choice()
        leaf.setup(services=_services(ScriptedAgent(), g, learned))
        leaf.tick_once()
        plan = py_trees.blackboard.Blackboard.storage[b.NS + "plan"]
        assert py_trees.blackboard.Blackboard.storage[b.NS + "final_node"] == chosen, learned
        along = np.asarray((learned["approach"].get("along") or learned["approaches_by_shape"][0]["along"]), float)
        assert plan["tie_break"] == "along"
        assert np.isclose(plan["along_reach"], g.g[chosen, :2].astype(float) @ along[:2] / np.linalg.norm(along[:2]))
    # the shape entry without along keeps its cosine: the upright entry's -1 picks node 10
    _write_blackboard({"candidates": nodes, "target": target, "situation": situation})
    leaf = _Choice()
    leaf.setup(services=_services(ScriptedAgent(), g, {"approach": {"g_f~o": -1.0, "along": [1.0, 0.0, 0.0]},
                                                       "approaches_by_shape": [{"name": "upright", "o": [0.0, -10.0, 0.0],
                                                                                "g_f~o": -1.0}]}))
    leaf.tick_once()
    assert py_trees.blackboard.Blackboard.storage[b.NS + "final_node"] == 10
    # in the image only: a disparity part however long does not count (node 10's 100 px)
    g.g[10, 2] = 100.0
    _write_blackboard({"candidates": nodes, "target": target, "situation": situation})
    leaf = _Choice()
    leaf.setup(services=_services(ScriptedAgent(), g, {"approach": {"g_f~o": -1.0, "along": [0.0, 1.0, 1.0]}}))
    leaf.tick_once()
    assert py_trees.blackboard.Blackboard.storage[b.NS + "final_node"] == 20


@pytest.mark.parametrize("bad", [[0.0, 0.0, 0.0], [0.0, 0.0, 5.0], [1.0, 2.0], [1.0, float("nan"), 0.0], "up",
                                 ["a", "b", "c"]])
def test_a_learned_along_that_is_not_a_gripper_vector_is_named(bad):
    from ppsframework.choices import LearnedChoices

    with pytest.raises(ValueError, match=r"learned approach along = .*allowed: a gripper vector \(u, v, d\)"):
        LearnedChoices.from_dict({"approach": {"g_f~o": -1.0, "along": bad}})
    with pytest.raises(ValueError, match=r"learned approach of lying: along = .*allowed: a gripper vector"):
        LearnedChoices.from_dict({"approaches_by_shape": [{"name": "lying", "o": [0, 1, 0], "g_f~o": 0.0,
                                                           "along": bad}]})


def test_an_unknown_tie_break_is_named():
    import ppsframework.actions.behaviours as b

    g, _ = linear_graph(20, seed=1)
    target = ObjectRep("green", np.zeros(SHAPE, bool), np.array([1.9, 2.1]), np.array([72.5, 54.5, 2.0]),
                       np.array([0.0, -10.0, 0.0]))
    _write_blackboard({"candidates": np.arange(5), "target": target, "situation": None})  # fails first
    leaf = _Choice()
    leaf.setup(services=_services(ScriptedAgent(), g, {"approach": {"g_f~o": -1.0, "tie_break": "tallest"}}))
    with pytest.raises(ValueError, match="tie_break = 'tallest'; allowed: cosine, longest_g"):
        leaf.tick_once()


def test_the_shared_tail_composed_twice_keeps_every_name_distinct():
    import py_trees

    from ppsframework.actions.trees import act_and_classify, create_reach_tree

    root = py_trees.composites.Sequence("Twice", memory=True,
                                        children=[*act_and_classify(2), *act_and_classify(2, prefix="Again")])
    names = [n.name for n in root.iterate()]
    assert len(names) == len(set(names)) and "AgainClassify" in names and "Classify" in names
    # the built-in trees keep the names their records use
    assert "MoveForwardWatching" in [n.name for n in create_reach_tree("random").iterate()]


# ------------------------------------------------------------------------ reactive motion leaves
def _tick_counts(root, services):
    """Run ``root``; how many ticks it took and how many of them ended RUNNING."""
    py_trees.blackboard.Blackboard.storage.clear()
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup(services=services)
    ticks = running = 0
    while root.status not in (py_trees.common.Status.SUCCESS, py_trees.common.Status.FAILURE):
        tree.tick()
        ticks += 1
        running += root.status == py_trees.common.Status.RUNNING
    return ticks, running


def test_a_moving_leaf_advances_one_waypoint_per_tick(graph):
    agent = ScriptedAgent()
    services = _services(agent, graph, seed=3)
    n_fwd = run_tree(create_explore_tree(), services)["forward"]["waypoints"]
    agent = ScriptedAgent()
    ticks, running = _tick_counts(create_explore_tree(), _services(agent, graph, seed=3))
    # forward: n waypoint events and the end; back: n waypoints (home included) and the end
    assert running == (n_fwd + 1) + (n_fwd + 1) - 1
    assert ticks == running + 1


@pytest.mark.parametrize("learned_stop", [True, False])
def test_the_reflex_guard_stops_the_arm_only_when_learned(graph, learned_stop):
    agent = GraspingAgent(graph)
    services = _services(agent, graph, {"bump_detector": TwoClusters(0.5, 5, 100, 0.0, 1.0)})
    services.perception = GraspingPerception(agent)
    services.stop_on_reflex = learned_stop
    out = run_tree(create_reach_tree("random"), services)
    fwd = out["forward"]
    assert fwd["reflex"] and fwd["reached_final"]
    if learned_stop:
        assert fwd["stopped_by"] == "reflex" and fwd["stopped_at"] == fwd["waypoints"] - 2
    else:  # the fingers closed, the arm carried on to the final pose
        assert fwd["stopped_by"] == "end" and fwd["stopped_at"] == fwd["waypoints"] - 1


class StopAfter(py_trees.behaviour.Behaviour):
    """A user's monitor: succeeds once the running motion has reached ``k`` waypoints."""

    def __init__(self, name, k):
        super().__init__(name)
        self.k = k
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key="/trial/motion", access=py_trees.common.Access.READ)

    def update(self):
        if self.bb.exists("/trial/motion") and self.bb.get("/trial/motion").reached >= self.k:
            return py_trees.common.Status.SUCCESS
        return py_trees.common.Status.RUNNING


def test_a_monitor_in_parallel_preempts_a_move_without_touching_the_leaf(graph):
    from ppsframework.actions import behaviours as b

    agent = ScriptedAgent()
    services = _services(agent, graph, seed=3)
    n = run_tree(create_explore_tree(), services)["forward"]["waypoints"]
    assert n > 3
    root = py_trees.composites.Sequence("Explore", memory=True, children=[
        b.ObserveScene("ObserveScene"), b.ChooseFinalNode("RandomFinalNode", mode="random"),
        b.PlanPath("ShortestPath"),
        py_trees.composites.Parallel("MoveWithMonitor",
                                     policy=py_trees.common.ParallelPolicy.SuccessOnOne(),
                                     children=[b.MoveForwardWatching("MoveForwardWatching"),
                                               StopAfter("StopAfter2", 2)]),
        b.ReturnHome("ReturnHome")])
    out = run_tree(root, _services(ScriptedAgent(), graph, seed=3))
    assert out["forward"]["stopped_by"] == "preempted" and out["forward"]["stopped_at"] == 2
    assert out["returned"]["nodes"][0] == out["plan"]["path"][3], "home from where the monitor stopped it"


def test_a_guard_policy_outside_the_allowed_values_is_rejected():
    from ppsframework.actions.behaviours import StopArmOnReflex

    with pytest.raises(ValueError, match="allowed: learned, innate"):
        StopArmOnReflex("g", policy="always")


def test_obstacles_keep_the_final_hand_and_the_path_off_them(graph):
    """AvoidObstacles drops the candidates whose stored hand meets an obstacle (any object but
    the target), keeping them all when every one would go; PlanPath(avoid_obstacles) plans
    round every edge whose swept mask and depth meet one."""
    import ppsframework.actions.behaviours as b

    hand = graph.hand
    cand = np.arange(40)
    blocker = hand.get(5) | hand.get(6)  # an obstacle where nodes 5 and 6 put the hand
    target = ObjectRep("green", hand.get(30), np.array([-100.0, 100.0]), np.zeros(3), np.zeros(3))
    obstacle = ObjectRep("cyan", blocker, np.array([-100.0, 100.0]), np.zeros(3), np.zeros(3))
    _write_blackboard({"candidates": cand, "target": target, "objects": {"green": target, "cyan": obstacle}})
    leaf = b.AvoidObstacles("AvoidObstacles")
    leaf.setup(services=_services(ScriptedAgent(), graph))
    leaf.tick_once()
    kept = py_trees.blackboard.Blackboard.storage[b.NS + "candidates"]
    met = set(np.nonzero(graph.candidates(blocker, obstacle.d_range, which="hand"))[0].tolist())
    assert {5, 6} <= met and set(kept.tolist()) == set(cand.tolist()) - met
    # the plan counts the edges an obstacle blocks and keeps off them; with no way round (the
    # test graph is nearly a chain) it falls back to the plain path and says so
    far = 100
    plain = graph.shortest_path(far)
    on_path = ObjectRep("cyan", hand.get(plain[len(plain) // 2]), np.array([-100.0, 100.0]),
                        np.zeros(3), np.zeros(3))
    swept = graph.swept_intersects(on_path.mask, on_path.d_range)
    _write_blackboard({"final_node": far, "plan": {}, "obstacles": [on_path]})
    plan = b.PlanPath("PlanPath", avoid_obstacles=True)
    plan.setup(services=_services(ScriptedAgent(), graph))
    plan.tick_once()
    out = py_trees.blackboard.Blackboard.storage[b.NS + "plan"]
    assert out["obstacle_edges"] == int(swept.sum()) > 0
    round_it = graph.shortest_path(far, exclude_edges=np.nonzero(swept)[0])
    assert out["path"] == (round_it if round_it is not None else plain)
    assert out["edges_excluded"] == ("obstacles" if round_it is not None else "none")
    # an obstacle everywhere: every candidate kept
    _write_blackboard({"candidates": cand, "objects": {"green": target, "cyan": ObjectRep(
        "cyan", np.ones_like(blocker), np.array([-100.0, 100.0]), np.zeros(3), np.zeros(3))}})
    leaf.tick_once()
    assert set(py_trees.blackboard.Blackboard.storage[b.NS + "candidates"].tolist()) == set(cand.tolist())


def test_a_wrist_chosen_by_shape_comes_from_an_object_seen_alike(graph):
    """by_shape weighs the target's axis o: a joint-nearer example on an object seen otherwise
    (o across the image, a block lying down) loses to one seen like the target; examples
    without o drop out then; by_shape 0 is the paper's nearest in the joints."""
    import ppsframework.actions.behaviours as b

    q = graph.q[50].astype(float)
    upright, lying = np.array([0.0, -10.8, 8.3]), np.array([-5.0, -12.0, -4.7])
    near, far = q + 0.01, q + 0.2
    examples = [{"q": near.tolist(), "wrist": 1.0, "o": lying.tolist()},
                {"q": far.tolist(), "wrist": 2.0, "o": upright.tolist()},
                {"q": q.tolist(), "wrist": 3.0}]  # joint-nearest of all, no o
    target = ObjectRep("green", np.zeros(SHAPE, bool), np.array([1.9, 2.1]), np.zeros(3), upright + 0.5)
    chosen = {}
    for by_shape in (0.0, 0.05):
        _write_blackboard({"q_final": q, "plan": {}, "target": target})
        leaf = b.WristFromExamples("WristFromExamples", by_shape=by_shape)
        leaf.setup(services=_services(ScriptedAgent(), graph, {"wrist_examples": examples}))
        leaf.tick_once()
        chosen[by_shape] = py_trees.blackboard.Blackboard.storage[b.NS + "wrist"]
        plan = py_trees.blackboard.Blackboard.storage[b.NS + "plan"]
    assert chosen == {0.0: 3.0, 0.05: 2.0}
    assert np.isclose(plan["wrist_shape_distance"], np.linalg.norm([0.5, 0.5, 0.5]))
    with pytest.raises(ValueError, match=r"by_shape = -1.0; allowed: >= 0"):
        b.WristFromExamples("WristFromExamples", by_shape=-1.0)


def test_an_approach_learned_by_shape_sets_the_cosine_sought(graph):
    """With approaches learned per object seen, the cosine sought is the one learned on the
    object whose o is nearest the target's: an entry at C = 0 for a target seen like it picks
    the candidate across the axis (node 30, C = -0.21), where the rule's -1 picks node 10."""
    import ppsframework.actions.behaviours as b

    g, nodes, target, situation = _three_candidates(graph)
    for entries, chosen in (((), 10),
                            (({"name": "lying", "o": [0.0, -10.0, 0.0], "g_f~o": 0.0},
                              {"name": "upright", "o": [0.0, -10.0, 9.0], "g_f~o": -1.0}), 30),
                            (({"name": "lying", "o": [-8.0, 0.0, -5.0], "g_f~o": 0.0},
                              {"name": "upright", "o": [0.0, -10.0, 1.0], "g_f~o": -1.0}), 10)):
        _write_blackboard({"candidates": nodes, "target": target, "situation": situation})
        leaf = _Choice()
        leaf.setup(services=_services(ScriptedAgent(), g, {"approach": {"g_f~o": -1.0},
                                                           "approaches_by_shape": list(entries)}))
        leaf.tick_once()
        plan = py_trees.blackboard.Blackboard.storage[b.NS + "plan"]
        assert py_trees.blackboard.Blackboard.storage[b.NS + "final_node"] == chosen
        if entries:
            nearest = "lying" if chosen == 30 else "upright"
            assert plan["approach_shape"] == nearest and plan["cos_rule"] == (0.0 if chosen == 30 else -1.0)
        else:
            assert "cos_rule" not in plan

"""benchmarks/bench_exact_aim.py solves the final pose's correction on the arm's true kinematics:
the pose it returns must put the beam where the aim says, and a re-run must aim so."""
import json
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from ppsframework.conformance import _safe_pose_near_rest, block_between_the_fingers

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import bench_exact_aim as exact  # noqa: E402

#: a pre-shape's joint change from the aimed pose that leaves the hand's axis line
OFF_AXIS = np.array([0.15, -0.2, 0.1, 0.25, -0.1, 0.2, 0.0])


@pytest.fixture
def baxter_near_rest():
    """Baxter with a 4 cm block standing between its open fingers, its joint limits, and a safe
    pose near its rest pose."""
    body = block_between_the_fingers("baxter", 0.04)
    try:
        yield body, np.asarray(body.info.limits, float), _safe_pose_near_rest(body, seed=4, scale=0.1)
    finally:
        body.close()


def test_an_unknown_aim_is_refused_with_the_allowed_values():
    with pytest.raises(ValueError, match="allowed: perceived, jacobian, true, level, aligned, straight"):
        exact.exact_correction(None, "maybe")


@pytest.mark.slow
def test_the_exact_correction_puts_the_beam_where_the_aim_says(baxter_near_rest):
    body, limits, q0 = baxter_near_rest
    beam0 = exact._beam_uvd(body, limits, q0)
    offset = np.array([0.8, -0.6, 1.2])  # the node's palm centre, seen off the beam's
    graph = SimpleNamespace(q=q0[None], c_palm=(beam0 + offset)[None])
    target = beam0 + np.array([4.0, -3.0, 1.5])  # a perceived centre c^t a few pixels away

    q = exact.exact_correction(body, "perceived")(graph, 0, target, limits)
    assert np.abs(exact._beam_uvd(body, limits, q) - (target - offset)).max() < 0.05
    assert 0 < np.linalg.norm(q - q0) < 0.5

    block = exact._true_centre(body, target)  # the block standing between the fingers
    q = exact.exact_correction(body, "true")(graph, 0, target, limits)
    assert np.abs(exact._beam_uvd(body, limits, q) - block).max() < 0.05

    tilted = q.copy()
    tilted[body.info.wrist_joint] += 0.8  # the hand rolled: the line between the pads tilts
    graph.q = tilted[None]
    assert exact.finger_line_rise(body, limits, tilted) > np.sin(np.radians(10))
    q = exact.exact_correction(body, "level")(graph, 0, target, limits)
    assert np.abs(exact._beam_uvd(body, limits, q) - block).max() < 0.05
    assert exact.finger_line_rise(body, limits, q) < np.sin(np.radians(2))


@pytest.mark.slow
def test_a_re_run_with_the_true_aim_brings_the_beam_onto_the_block_s_centre(tiny_run, tmp_path):
    out = subprocess.run([sys.executable, exact.__file__, str(tiny_run), "--from", "grasp_test",
                          "--aim", "true", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-2000:]
    assert any(line.startswith("| grasp_test | 2 | ") for line in out.stdout.splitlines()), out.stdout
    figure = tmp_path / "rows-true.png"  # the grasp rows beside the paper's, drawn
    assert f"the grasp rows beside the paper's: {figure}" in out.stdout and figure.read_bytes()[:4] == b"\x89PNG"
    records = [json.loads(line) for line in
               (tmp_path / "true" / tiny_run.name / "records" / "grasp_test.jsonl").read_text().splitlines()]
    aimed = [r["truth"]["approach"] for r in records
             if (r.get("plan") or {}).get("q_corrected") and (r.get("truth") or {}).get("approach")]
    assert aimed, "the re-run's trials aimed a corrected final pose"
    for a in aimed:
        assert np.abs(a["offset_mm"]).max() < 1.0, a
    recorded = [json.loads(line) for line in (tiny_run / "records" / "grasp_test.jsonl").read_text().splitlines()]
    assert [r["placement"] for r in records] == [r["placement"] for r in recorded]


@pytest.mark.slow
def test_with_no_aim_the_run_is_split_as_recorded_and_nothing_is_copied(tiny_run, tmp_path):
    out = subprocess.run([sys.executable, exact.__file__, str(tiny_run), "--from", "grasp_test",
                          "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    summary = json.loads((tiny_run / "summary.json").read_text())["stages"]["grasp_test"]
    row = f"| grasp_test | {summary['trials']} | {summary['palmar_bump'] + summary['grasp']} / {summary['true_grasp']} |"
    assert row in out.stdout.splitlines(), out.stdout
    assert "as recorded at commit" in out.stdout and "the final motion's stray" in out.stdout
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["rows-recorded.png"]  # no copy


def test_a_stage_the_run_lacks_is_refused_before_anything_is_copied(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text(json.dumps({"config": {"curriculum": {"stages": {"babble": {}}}}}))
    out = subprocess.run([sys.executable, exact.__file__, str(run), "--from", "grasp_test", "--aim", "true",
                          "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=300)
    assert out.returncode != 0 and "no stage 'grasp_test'" in out.stderr and "it has: babble" in out.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_only_the_candidates_whose_hand_points_steeply_down_are_kept_while_one_does():
    from ppsframework.actions.behaviours import Status

    body = block_between_the_fingers("baxter", 0.04)
    try:
        limits = np.asarray(body.info.limits, float)
        poses = [_safe_pose_near_rest(body, seed=s, scale=0.6) for s in range(12)]
        tilts = np.array([exact.axis_tilt(body, q) for q in poses])
        for q, tilt in zip(poses, tilts):  # the approach's ground truth measures the same angle
            # (in the frame of the block as it settled on the table, within a hundredth of a degree)
            assert abs(body.approach_truth(np.clip(q, limits[:, 0], limits[:, 1]), "green")["axis_tilt_deg"]
                       - tilt) < 0.01
        assert tilts.max() - tilts.min() > 5, tilts  # the poses point differently
        cut = float(np.median(tilts))

        class Leaf:  # what the replaced update reads and writes of a tree's leaf
            services = SimpleNamespace(graph=SimpleNamespace(q=np.array(poses), n_nodes=len(poses)))
            board = {}
            get, set = board.__getitem__, board.__setitem__

        def own(leaf):
            leaf.set("candidates", np.arange(len(poses)))
            return Status.SUCCESS

        leaf = Leaf()
        assert exact.steep_candidates(body, cut, own)(leaf) == Status.SUCCESS
        assert leaf.board["candidates"].tolist() == np.nonzero(tilts <= cut)[0].tolist()
        exact.steep_candidates(body, tilts.min() - 1, own)(leaf)  # none is steep enough: all kept
        assert leaf.board["candidates"].tolist() == list(range(len(poses)))
    finally:
        body.close()


def test_the_trials_are_split_by_the_aimed_pose_s_ground_truth_and_a_sweep_s_tries_left_out(tmp_path):
    def trial(axis, reflex, held, cos=None):
        return {"forward": {"reflex": reflex}, "plan": {} if cos is None else {"cos_gf_o": cos},
                "truth": {"grasp": held, "approach": {"axis_tilt_deg": axis, "finger_tilt_deg": 5.0}}}

    run = tmp_path / "run"
    (run / "records").mkdir(parents=True)
    trials = [trial(35, True, True, -0.9), trial(38, True, False, -1.0), trial(55, False, False, 0.1),
              trial(75, True, False, 0.0), {"forward": {"reflex": True}, "truth": {"grasp": True}}]
    (run / "records" / "grasp_cosine.jsonl").write_text("".join(json.dumps(r) + "\n" for r in trials))
    (run / "records" / "fine_tune.jsonl").write_text(json.dumps(trial(10, True, True)) + "\n")  # a sweep's try
    (run / "summary.json").write_text(json.dumps({"stages": {"grasp_cosine": {"trials": 5},
                                                             "fine_tune": {"trials": 2}}}))
    axis = exact.by_band(exact.aimed_trials([run], ["grasp_cosine", "fine_tune"]), exact._approach("axis_tilt_deg"),
                         exact.AXIS_TILTS)
    assert [x[:3] for x in axis] == [(2, 2, 1), (0, 0, 0), (1, 0, 0), (1, 1, 0)]
    assert axis[0][3] == [35, 38]
    _, value, bands, labels = next(s for s in exact.SPLITS if s[0].startswith("C(g_f, o)"))
    by_cos = exact.by_band(exact.aimed_trials([run], ["grasp_cosine"]), value, bands)
    assert dict(zip(labels, (x[0] for x in by_cos))) == {"-1.0": 2, "-0.5": 0, "+0.0": 2, "+0.5": 0, "+1.0": 0}


def _preshape_leaf(q_f, limits, translated_q):
    """A stand-in for the agent's Preshape leaf: one node at ``q_f`` seeing g_f = (3, 4, 0), a
    learned pre-shape of 10 px, the graph's translation ``translated_q``; and its blackboard."""
    graph = SimpleNamespace(q=q_f[None], g=np.array([[3.0, 4.0, 0.0]]), jacobian=lambda i: (None, None, 7),
                            translated_q=translated_q)
    store = {"final_node": 0, "q_final": q_f.copy(), "plan": {}}
    services = SimpleNamespace(graph=graph, agent=SimpleNamespace(info=SimpleNamespace(limits=limits)),
                               learned=SimpleNamespace(approach=SimpleNamespace(preshape_length=10.0)))
    return SimpleNamespace(services=services, get=store.__getitem__, set=store.__setitem__,
                           has=lambda key: False), store


@pytest.mark.slow
def test_the_jacobian_aim_solves_the_pre_shape_s_translation_on_the_arm_s_kinematics(baxter_near_rest):
    from ppsframework.actions import behaviours

    body, limits, q0 = baxter_near_rest
    asked = []
    leaf, store = _preshape_leaf(q0, limits, lambda q, delta_c, **_: asked.append(delta_c) or q)
    own_translation = leaf.services.graph.translated_q
    undo = exact.install(body, "jacobian")
    try:
        assert behaviours.Preshape.update(leaf) == behaviours.Status.SUCCESS
    finally:
        undo()
    q_p, q_f = store["approach"]
    moved = exact._beam_uvd(body, limits, q_p) - exact._beam_uvd(body, limits, q_f)
    assert np.abs(moved - np.array([-6.0, -8.0, 0.0])).max() < 0.05  # 10 px back along g_f
    w = body.info.wrist_joint % len(q0)
    assert q_p[w] == q0[w] and np.linalg.norm(q_p - q0) > 0.01  # the roll held, the arm moved
    assert store["plan"]["q_preshape"] == q_p.tolist() and store["path_goal"] == 0
    assert not asked and leaf.services.graph.translated_q is own_translation  # not asked, and back


@pytest.mark.slow
def test_the_aligned_aim_starts_the_one_segment_on_the_hand_s_axis_where_the_straight_one_starts(baxter_near_rest):
    from ppsframework.actions import behaviours

    body, limits, q0 = baxter_near_rest
    back = q0.copy()
    back[1] -= 0.15  # the agent's own pre-shape: the shoulder raised, off the hand's axis
    leaf, store = _preshape_leaf(q0, limits, lambda q, delta_c, **_: back)
    own_drive = body._drive
    undo = exact.install(body, "aligned")
    try:
        assert behaviours.Preshape.update(leaf) == behaviours.Status.SUCCESS
        assert body._drive == own_drive  # one joint-space segment: the body's own motion
    finally:
        undo()
    q_p, q_f = store["approach"]
    chain = exact.straight_approach(body, limits, back, q0)
    assert np.array_equal(q_p, chain[0]) and np.array_equal(q_f, q0)
    beam, axis, _ = exact.hand_frame(body, limits, q0)
    start = exact.hand_frame(body, limits, q_p)[0] - beam
    own_start = exact.hand_frame(body, limits, back)[0] - beam
    assert np.linalg.norm(np.cross(start, axis)) < 1e-3 < np.linalg.norm(np.cross(own_start, axis))
    assert np.linalg.norm(start) == pytest.approx(np.linalg.norm(own_start), abs=1e-3)


@pytest.mark.slow
def test_the_straight_approach_keeps_the_beam_on_the_hand_s_axis_every_two_centimetres(baxter_near_rest):
    body, limits, q_f = baxter_near_rest
    q_p = q_f + OFF_AXIS  # a pre-shape off the axis line

    def beam_and_axis(q):
        return exact.hand_frame(body, limits, q)[:2]

    beam_f, axis = beam_and_axis(q_f)
    assert np.allclose(beam_f, body._hand_point(body.check_pose(q_f)))  # the beam's centre
    back = np.linalg.norm(beam_and_axis(q_p)[0] - beam_f)
    chain = exact.straight_approach(body, limits, q_p, q_f)
    assert np.array_equal(chain[-1], q_f) and len(chain) == int(np.ceil(back / exact.STRAIGHT_STEP)) + 1
    beams = np.array([beam_and_axis(q)[0] for q in chain])
    d = beams - beam_f
    along = -(d @ axis)
    off_axis = np.linalg.norm(d + along[:, None] * axis, axis=1)
    assert off_axis.max() < 5e-4, off_axis  # on the axis line within half a millimetre
    assert abs(along[0] - back) < 5e-4 and np.all(np.diff(along[::-1]) > 0)
    assert np.diff(along[::-1]).max() <= exact.STRAIGHT_STEP + 5e-4
    w = body.info.wrist_joint
    assert all(q[w] == q_f[w] for q in chain)  # the roll held
    # the joint-space segment from q_p, which the agent drives, leaves the line
    mid = beam_and_axis((q_p + q_f) / 2)[0] - beam_f
    assert np.linalg.norm(mid + (-(mid @ axis)) * axis) > 5e-3


def test_a_registered_segment_is_driven_through_its_chain_and_any_other_is_the_body_s_own():
    targets, own_calls = [], []

    class Body:  # what along_chains drives: the interpolation of a SapienArmBody
        def _interpolate(self, a, c, max_step, armed):
            n = max(1, int(np.ceil(np.max(np.abs(c - a) / max_step))))
            for s in range(1, n + 1):
                targets.append(a + (c - a) * (s / n))
                if armed() and len(targets) == 3:  # the beam broke
                    yield

    def own(start, goal, max_step, armed):
        own_calls.append((start.tolist(), goal.tolist()))
        yield from ()

    chain = [np.array([0.0, 0.0]), np.array([0.1, 0.05]), np.array([0.2, 0.0]), np.array([0.3, 0.0])]
    drive = exact.along_chains(Body(), {exact._segment_key(chain[0], chain[-1]): chain}, own)
    fired = list(drive(chain[0], chain[-1], np.array([0.05, 0.05]), lambda: True))
    # two steps a piece of 0.1 at 0.05 a step, through the chain's middle poses, then own settles
    assert np.allclose(targets, [[0.05, 0.025], [0.1, 0.05], [0.15, 0.025], [0.2, 0.0]])
    assert fired == [None]  # the beam broke once, at the third target
    assert own_calls == [([0.2, 0.0], [0.3, 0.0])]
    targets.clear()
    list(drive(np.array([1.0, 1.0]), chain[-1], np.array([0.05, 0.05]), lambda: True))
    assert targets == [] and own_calls[-1] == ([1.0, 1.0], [0.3, 0.0])


@pytest.mark.slow
def test_the_final_motion_s_stray_and_angles_are_zero_along_the_axis_and_not_off_it(baxter_near_rest):
    body, limits, q_f = baxter_near_rest
    off = q_f + OFF_AXIS
    # 2 cm back along the axis: one joint-space segment that short stays on it (a longer one,
    # both ends on the axis, bows off it)
    on = exact.straight_approach(body, limits, off, q_f)[-2]
    beam, axis, _ = exact.hand_frame(body, limits, q_f)
    seen = exact.seen_uvd(body, np.stack([beam, beam - 0.05 * axis]))
    graph = SimpleNamespace(q=q_f[None], g=np.stack([seen[0] - seen[1], [1.0, 0.0, 0.0]]))

    def rec(q_p, node=0, length=None):
        return {"plan": {"q_preshape": q_p.tolist(), "q_corrected": q_f.tolist(), "final_node": node,
                         "preshape_length": length}}

    straight = exact.final_motion(body, graph, rec(on), True)
    assert straight["stray_mm"] < 0.5 and straight["motion_deg"] < 0.5 and straight["g_deg"] < 0.01
    askew = exact.final_motion(body, graph, rec(off), True)
    assert askew["stray_mm"] > 5 and askew["motion_deg"] > 5
    assert askew["length_mm"] == pytest.approx(1000 * np.linalg.norm(body._hand_point(body.check_pose(off)) - beam))
    # the pre-shape's translation made exact: 2 cm back along a g_f seen along the axis, as `on`
    assert askew["exact_translation_stray_mm"] is None
    length = float(np.linalg.norm(exact._beam_uvd(body, limits, on) - exact._beam_uvd(body, limits, q_f)))
    assert exact.final_motion(body, graph, rec(off, length=length), True)["exact_translation_stray_mm"] < 0.5
    graph.q = np.stack([q_f, q_f])
    assert exact.final_motion(body, graph, rec(on, node=1), True)["g_deg"] > 5  # a g_f seen askew
    assert exact.final_motion(body, graph, {"plan": {"q_corrected": q_f.tolist()}}, True) is None
    rolled = on.copy()
    rolled[body.info.wrist_joint] += 0.5  # a recorded pre-shape roll that the waypoints replaced
    assert exact.final_motion(body, graph, rec(rolled), False) == exact.final_motion(body, graph, rec(on), False)
    assert exact.final_motion(body, graph, rec(rolled), True) != exact.final_motion(body, graph, rec(on), True)

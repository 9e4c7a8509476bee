"""The Baxter body: reproducible resets, motion, the break-beam and reflex, safety, bad input."""
from __future__ import annotations

import numpy as np
import pytest

from ppsframework.body import AgentView, Placement
from ppsframework.senses import Senses

# Poses found by sampling around the rest pose and checked here against the body's own verdict.
SELF_COLLIDING = [-1.303, -1.789, -0.114, 2.186, 0.504, 0.098, 0.895]


def test_senses_have_the_documented_shapes(body):
    s = body.senses()
    w, h = body.info.image_size
    assert isinstance(s, Senses)
    assert s.q.shape == (body.info.n_joints,)
    assert s.rgb.shape == (h, w, 3) and s.rgb.dtype == np.uint8
    assert s.disparity.shape == (h, w) and s.disparity.dtype == np.float32
    assert 0.0 <= s.aperture <= 1.0
    assert np.isnan(s.disparity).any(), "background pixels have no depth and are marked NaN"
    assert np.nanmin(s.disparity) > 0


def test_disparity_is_larger_for_nearer_things(body, world):
    body.hold_marker(True)
    s = body.senses()
    hand = world.perception.hand(s)
    table_far = np.nanmedian(s.disparity[100:110, 100:120])
    assert hand is not None and hand.c_palm[2] > table_far


def test_disparity_is_focal_length_times_baseline_over_depth(body, world):
    # d = f·b/z in pixels (b = 1 m by default): checked at the palm against the camera geometry
    from ppsframework.plugins.bodies import sapien_world as sw

    body.hold_marker(True)
    s = body.senses()
    hand = world.perception.hand(s)
    _, z = sw.project(body.ground_truth().hand_position[None], body._cam_matrix, body._K)
    expected = body._K[1, 1] * body.p.disparity_baseline / float(z[0])
    assert hand.c_palm[2] == pytest.approx(expected, rel=0.05)


def test_bad_disparity_baseline_is_named():
    from ppsframework.plugins.bodies.baxter import BaxterBody, BaxterParams

    with pytest.raises(ValueError, match=r"disparity_baseline = 0.0; allowed: > 0"):
        BaxterBody(BaxterParams(disparity_baseline=0.0))


def test_seeded_placements_and_reset_are_reproducible(body):
    a = body.random_placements(np.random.default_rng(7), 3)
    b = body.random_placements(np.random.default_rng(7), 3)
    assert a == b
    assert body.random_placements(np.random.default_rng(8), 3) != a
    body.place_blocks(a[0])
    s1 = body.senses()
    q = body.info.rest_q.copy()
    q[0] += 0.2
    body.move_through([q], 1.0)
    body.reset_arm()
    body.place_blocks(a[0])
    s2 = body.senses()
    assert np.array_equal(s1.rgb, s2.rgb)
    np.testing.assert_allclose(s1.q, s2.q, atol=1e-6)


def test_placements_keep_blocks_apart_and_on_the_table(body, world):
    for pl in body.random_placements(np.random.default_rng(3), 5):
        xy = np.array(pl.xy)
        d = np.linalg.norm(xy[:, None] - xy[None], axis=-1) + np.eye(len(xy)) * 9
        assert d.min() >= world.scene.min_separation
        body.place_blocks(pl)
        gt = body.ground_truth(with_masks=True)
        assert all(b.on_table and not b.displaced for b in gt.blocks)
        for spec in world.scene.blocks:
            assert gt.masks[f"block_{spec.name}"].sum() > 10, "each block is visible at rest"


def test_a_move_reaches_its_target(body):
    q1 = body.info.rest_q + np.array([0.15, 0.05, -0.1, 0.1, 0.1, -0.1, 0.2])
    assert body.is_safe(q1)
    res = body.move_through([body.info.rest_q, q1], 1.0, record=True)
    assert res.stopped_by == "end" and res.reached == 1 and not res.reflex_fired
    assert len(res.senses) == 2
    assert np.max(np.abs(res.q_end - q1)) < 5e-3
    np.testing.assert_allclose(res.senses[-1].q, res.q_end, atol=1e-6)


def test_a_motion_at_a_fraction_of_the_pace_takes_that_many_times_the_steps(body, monkeypatch):
    """``speed`` scales the interpolation: a segment at pace 0.4 is driven in ceil(1 / 0.4) as
    many targets, and still ends at its waypoint."""
    q0 = body.info.rest_q
    q1 = q0 + np.array([0.1, -0.05, 0.0, 0.08, 0.0, 0.0, 0.1])
    monkeypatch.setattr(body, "_segment_is_free", lambda a, b: False)  # simulate every step
    targets = []
    set_targets = body._set_arm_targets
    monkeypatch.setattr(body, "_set_arm_targets", lambda q: (targets.append(q), set_targets(q)))
    counts = {}
    for speed in (None, 1.0, 0.4):
        body.reset_arm(q0, 1.0)
        targets.clear()
        res = body.move_through([q1], 1.0, speed=speed)
        assert res.stopped_by == "end" and np.max(np.abs(res.q_end - q1)) < 5e-3
        counts[speed] = len(targets)
    step = body.p.speed_scale * body._velocity * body.p.timestep
    full = int(np.ceil(np.max(np.abs(q1 - q0) / step)))
    slow = int(np.ceil(np.max(np.abs(q1 - q0) / (0.4 * step))))
    assert counts[None] == counts[1.0] >= full, "no pace given: the body's own"
    # the same holds and rests around the segment, and the segment in 'slow' targets, not 'full'
    assert counts[0.4] - counts[1.0] == slow - full and slow > 2 * full


@pytest.mark.parametrize("speed", [0.0, -0.5, 1.5, float("nan")])
def test_a_bad_pace_is_refused_before_anything_moves(body, speed):
    body.reset_arm(aperture=1.0)
    before = body.senses().q
    with pytest.raises(ValueError, match=r"speed = .* is outside its range; allowed: > 0 and <= 1"):
        AgentView(body).move_through([body.info.rest_q + 0.05], 1.0, speed=speed)
    np.testing.assert_array_equal(body.senses().q, before)


def test_stop_when_callback_stops_early(body):
    q = body.info.rest_q
    wps = [q + d for d in (np.full(7, 0.02), np.full(7, 0.04), np.full(7, 0.06))]
    res = body.move_through(wps, 1.0, stop_when=lambda i, s: i == 1)
    assert res.stopped_by == "callback" and res.reached == 1
    assert res.final is not None




def test_beam_clear_when_empty(body):
    assert not body.senses().beam_broken
    body.hold_marker(True)
    assert not body.senses().beam_broken, "the marker is seen, not felt"


@pytest.fixture
def tall_block_body():
    """A separate world whose one block is tall enough to reach between the fingers at rest."""
    from omegaconf import OmegaConf

    from ppsframework.world import build_world
    from tests.conftest import compose

    cfg = compose(["scene=one_block"])
    OmegaConf.update(cfg, "scene.blocks", [{"name": "green", "size": [0.03, 0.03, 0.24],
                                            "rgb": [0.1, 0.7, 0.2]}])
    w = build_world(cfg)
    yield w.body
    w.body.close()


def test_beam_breaks_and_reflex_closes_fingers_and_stops_arm(tall_block_body):
    body = tall_block_body
    body.reset_arm(aperture=1.0)
    hand = body.ground_truth().hand_position
    body.place_blocks(Placement(((float(hand[0]), float(hand[1])),)))
    assert body.senses().beam_broken
    q = body.info.rest_q.copy()
    target = q + np.array([0.3, 0, 0, 0, 0, 0, 0])
    res = body.move_through([target], 1.0)
    assert res.reflex_fired and res.stopped_by == "reflex"
    assert np.max(np.abs(res.q_end - q)) < 0.05, "the arm stopped near where the beam broke"
    s = body.senses()
    assert s.aperture < 0.8, "the fingers closed on the block"
    # the fingers stay closed through the next command (the grasp holds on the way back)
    res2 = body.move_through([q], 1.0)
    assert body.senses().aperture < 0.8 and not res2.reflex_fired


def test_the_beam_is_skipped_only_where_nothing_could_break_it(tall_block_body):
    """The raycast is not made where the pads are far from the table and every block; wherever
    it would find a block or the table, the precheck lets it be made."""
    body = tall_block_body
    rng = np.random.default_rng(3)
    body.reset_arm(aperture=1.0)
    hand = body.ground_truth().hand_position
    seen = {"skipped": 0, "hit": 0}
    for dx in (0.0, 0.02, 0.05, 0.12):
        body.place_blocks(Placement(((float(hand[0]) + dx, float(hand[1])),)))
        for k in range(40):  # at rest (the tall block between the fingers when dx = 0) and near it
            q = body.info.rest_q + rng.normal(0, 0.01 * k, body.info.n_joints)
            body.reset_arm(np.clip(q, body.info.limits[:, 0], body.info.limits[:, 1]), aperture=1.0)
            hit, may = body._beam_hit(), body._beam_may_meet()
            assert may or not hit, "the precheck skipped a beam that a block or the table breaks"
            assert body.beam_broken() == hit
            seen["skipped"] += not may
            seen["hit"] += hit
    assert seen["hit"] > 0 and seen["skipped"] > 0, seen


def test_at_rest_the_only_contacts_are_the_blocks_on_the_table(body):
    """The robot's base is fixed to the world: its stand on the floor is not a contact the
    physics solves at every step (and no other robot part touches anything at rest)."""
    body.place_blocks(body.random_placements(np.random.default_rng(0), 1)[0])
    for _ in range(5):
        body._step()
    pairs = {tuple(sorted((c.bodies[0].entity.name, c.bodies[1].entity.name))) for c in body.sim.get_contacts()}
    assert pairs == {(f"block_{b.name}", "table") for b in body.scene_cfg.blocks}


def _contact_trial(body, dx: float) -> np.ndarray:
    """Home, a block between the fingers, a swing that fires the reflex, the way back: the
    block's pose and the arm's joint angles at the end, as raw bits."""
    body.reset_arm(aperture=1.0)
    hand = body.ground_truth().hand_position
    body.place_blocks(Placement(((float(hand[0]) + dx, float(hand[1])),)))
    q = body.info.rest_q.copy()
    body.move_through([q + np.array([0.3, 0, 0, 0, 0, 0, 0])], 1.0)
    body.move_through([q + np.array([0.0, -0.2, 0, 0, 0, 0, 0]), q], 1.0)
    gt = body.ground_truth()
    return np.concatenate([gt.blocks[0].position, gt.blocks[0].quaternion, body.senses().q])


def test_a_trial_does_not_depend_on_the_trials_before_it(tall_block_body):
    # parallel workers and resumed runs replay a trial in a process with another history;
    # the physics must give the same bits (each placement starts a new physical world)
    from omegaconf import OmegaConf

    from ppsframework.world import build_world
    from tests.conftest import compose

    after_history = [_contact_trial(tall_block_body, dx) for dx in (0.0, 0.004, 0.008)][-1]
    cfg = compose(["scene=one_block"])
    OmegaConf.update(cfg, "scene.blocks", [{"name": "green", "size": [0.03, 0.03, 0.24],
                                            "rgb": [0.1, 0.7, 0.2]}])
    fresh = build_world(cfg).body
    try:
        alone = _contact_trial(fresh, 0.008)
    finally:
        fresh.close()
    np.testing.assert_array_equal(after_history, alone)


def test_the_fingers_close_no_faster_than_their_speed(body):
    """The reflex's closing moves the fingers' drive targets by at most ``finger_speed`` a second
    (the URDF's velocity limit when none is given), and the fingers follow no faster."""
    from ppsframework.plugins.bodies.sapien_arm import urdf_limits

    dt, lay = body.p.timestep, body.layout
    assert body._finger_step == pytest.approx(urdf_limits(lay.urdf, lay.fingers[:1])[0] * dt)
    saved = body._finger_step
    body._finger_step = 0.02 * dt  # 2 cm/s
    try:
        body.place_blocks(None)
        body.reset_arm(aperture=1.0)
        body._close_fingers()
        opening = [lay.finger_open]
        for _ in range(60):
            body._step()
            opening.append(body._aperture() * lay.finger_open)
        fell = -np.diff(opening)
        assert fell.max() <= 1.05 * 0.02 * dt, "no finger outran its speed"
        assert opening[0] - opening[-1] > 0.5 * 60 * 0.02 * dt, "the fingers did close"
    finally:
        body._finger_step = saved
        body.reset_arm(aperture=1.0)
    assert body._aperture() == pytest.approx(1.0), "a reset opens the hand at once"


def test_reflex_can_be_configured_not_to_stop_the_arm(tall_block_body):
    body = tall_block_body
    body.p.reflex_stops_arm = False
    try:
        body.reset_arm(aperture=1.0)
        hand = body.ground_truth().hand_position
        body.place_blocks(Placement(((float(hand[0]), float(hand[1])),)))
        target = body.info.rest_q + np.array([0.0, 0, 0, 0, 0, 0, 0.3])
        res = body.move_through([target], 1.0)
        assert res.reflex_fired and res.stopped_by == "end" and res.reached == 0
    finally:
        body.p.reflex_stops_arm = True


def test_is_safe_accepts_rest_and_rejects_table_and_self_collision(body):
    assert body.is_safe(body.info.rest_q)
    into_table = body.info.rest_q.copy()
    into_table[1] += 0.55
    v = body.is_safe(into_table)
    assert not v and v.reason == "table"
    v = body.is_safe(np.array(SELF_COLLIDING))
    assert not v and v.reason == "self"
    far = body.info.rest_q.copy()
    far[0] = body.info.limits[0, 0]
    far[1] = body.info.limits[1, 0]
    assert body.is_safe(far).reason == "out_of_view"
    beyond = body.info.rest_q.copy()
    beyond[3] = body.info.limits[3, 1] + 0.1
    assert body.is_safe(beyond).reason == "joint_limit"


@pytest.mark.parametrize("bad,match", [
    (np.nan, r"left_s1 = nan is outside its range; allowed: \[-2\.1470, 1\.0470\]"),
    (9.0, r"left_s1 = 9\.0 is outside its range"),
])
def test_bad_joint_target_names_joint_and_range(body, bad, match):
    q = body.info.rest_q.copy()
    q[1] = bad
    with pytest.raises(ValueError, match=match):
        body.move_through([q], 1.0)


def test_bad_shape_and_aperture_rejected(body):
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        body.move_through([np.zeros(6)], 1.0)
    with pytest.raises(ValueError, match=r"aperture = 1\.5 .*allowed: \[0, 1\]"):
        body.move_through([body.info.rest_q], 1.5)
    with pytest.raises(ValueError, match="aperture"):
        body.reset_arm(aperture=-0.1)


def test_block_off_the_table_is_rejected_with_coordinates(body):
    with pytest.raises(ValueError, match=r"block 'green' at \(2\.000, 0\.100\) is off the table; allowed x in"):
        body.place_blocks(Placement(((2.0, 0.1), (0.8, 0.2), (0.7, -0.1))))


def test_agent_view_exposes_no_ground_truth(body):
    view = AgentView(body)
    assert not hasattr(view, "ground_truth") and not hasattr(view, "is_safe")
    assert view.senses().q.shape == (7,)


def test_vulkan_failure_says_what_to_install(monkeypatch):
    import sapien

    from ppsframework.errors import RenderingUnavailableError
    from ppsframework.plugins.bodies import sapien_world

    def broken():
        raise RuntimeError("failed to find a rendering device")

    monkeypatch.setattr(sapien, "Scene", broken)
    with pytest.raises(RenderingUnavailableError, match="(?s)bookworm-backports.*mesa-vulkan-drivers"):
        sapien_world.new_scene(1 / 240)


def test_a_measured_jacobian_predicts_a_small_move_of_the_palm(body, world):
    """measure_jacobians' small motions give a Jacobian that predicts where the palm goes for
    a small move it did not make (several joints at once) to within a fraction of a pixel."""
    from types import SimpleNamespace

    from ppsframework.plugins.stages.babble import MeasureJacobiansParams, MeasureJacobiansStage
    from ppsframework.curriculum import Experimenter

    stage = MeasureJacobiansStage(MeasureJacobiansParams(delta=0.03))
    ctx = SimpleNamespace(agent=AgentView(body), world=Experimenter(body), perception=world.perception,
                          safety=body.is_safe)
    body.hold_marker(True)
    q0 = np.asarray(body.info.rest_q, float)
    J, info = stage._measure(ctx, q0)
    assert J is not None, info
    assert np.abs(J[:, :2]).max() > 10, "px per rad: the palm moves when the joints do"
    dq = np.array([0.02, -0.015, 0.01, 0.02, -0.01, 0.015, 0.0])
    body.reset_arm(q0)
    body.move_through([q0 + dq], 1.0)
    moved = world.perception.hand(body.senses()).c_palm - info["c0"]
    assert np.linalg.norm(moved[:2]) > 1.0, "a move the camera can see"
    np.testing.assert_allclose(moved, dq @ J, atol=0.35)


def test_approach_truth_puts_the_pads_around_a_block_at_the_hand(tall_block_body):
    body = tall_block_body
    body.reset_arm(aperture=1.0)
    q = body.info.rest_q.copy()
    hand = body.ground_truth().hand_position
    assert body.approach_truth(q, "green") is None, "no block placed yet"
    body.place_blocks(Placement(((float(hand[0]), float(hand[1])),)))
    a = body.approach_truth(q, "green")
    assert np.hypot(a["along_mm"], a["across_mm"]) < 1.5
    assert 0 <= a["yaw_to_face_deg"] <= 45 and 0 <= a["finger_tilt_deg"] <= 90
    assert (57.7 - 30 * np.sqrt(2)) / 2 - 0.1 <= a["clearance_mm"] <= (57.7 - 30) / 2 + 0.1
    assert a["below_top_mm"] > 0 and body.senses().beam_broken, "the pads straddle the block"
    assert body.approach_truth(q, "purple") is None, "not in this scene"
    body.place_blocks(Placement(((float(hand[0]) + 0.05, float(hand[1])),)))
    b = body.approach_truth(q, "green")
    assert abs(b["offset_mm"][0] + 50) < 1.5 and abs(np.hypot(b["along_mm"], b["across_mm"]) - 50) < 1.5
    assert not body.senses().beam_broken
    assert b["yaw_to_face_deg"] == pytest.approx(a["yaw_to_face_deg"], abs=0.05), "the hand did not move"


# ------------------------------------------------------------------ free motion (issue 19)
def test_the_swept_volume_kinematics_match_the_simulator_link_for_link(body):
    """ChainKinematics' batched forward kinematics put every link box corner where SAPIEN puts
    the link, and its reach bound holds for small moves anywhere in the joint ranges."""
    from ppsframework.plugins.bodies.sapien_arm import _link_boxes

    kin, rng, lim = body._kin, np.random.default_rng(7), body.info.limits
    groups = _link_boxes(body._check_links, body._arm_link_names, body.layout)
    qs = rng.uniform(lim[:, 0], lim[:, 1], size=(20, 7))
    mine = kin.points(qs)
    for q, pts in zip(qs, mine):
        full = kin._q_full.copy()
        full[body._arm_idx] = q
        body.check_robot.set_qpos(full)
        theirs = np.concatenate([c @ link.entity_pose.to_transformation_matrix()[:3, :3].T + link.entity_pose.p
                                 for g in groups for link, c in g])
        np.testing.assert_allclose(np.sort(pts, axis=0), np.sort(theirs, axis=0), atol=1e-5)
    dq = rng.normal(0, 0.02, size=qs.shape)
    moved = np.abs(kin.points(qs + dq) - mine).max(axis=(1, 2))
    assert np.all(moved <= np.abs(dq) @ kin.reach), "no point moves farther than the bound"


def test_a_free_move_ends_exactly_at_its_target_and_a_move_near_a_block_is_simulated(tall_block_body):
    body = tall_block_body
    body.reset_arm(aperture=1.0)
    hand = body.ground_truth().hand_position
    q = body.info.rest_q.copy()
    far = q + np.array([0.0, -0.15, 0, 0, 0, 0, 0])
    # a block far from the arm: the move needs no physics and ends exactly on target
    body.place_blocks(Placement(((float(hand[0]) + 0.25, float(hand[1]) - 0.3),)))
    for _ in range(600):  # let the tall block come to rest
        if body._still_block_boxes() is not None:
            break
        body.sim.step()
    assert body._segment_is_free(q, far)
    res = body.move_through([far], 1.0)
    np.testing.assert_allclose(res.q_end, far, atol=1e-6)  # the simulator keeps float32
    # the block between the fingers: the swing is simulated, the beam breaks and the fingers close
    body.reset_arm(aperture=1.0)
    body.place_blocks(Placement(((float(hand[0]), float(hand[1])),)))
    assert not body._segment_is_free(q, q + np.array([0.3, 0, 0, 0, 0, 0, 0])), "it starts at the block"
    res = body.move_through([q + np.array([0.3, 0, 0, 0, 0, 0, 0])], 1.0)
    assert res.reflex_fired and res.stopped_by == "reflex"


def test_free_motion_moves_the_same_blocks_as_simulating_every_step(tall_block_body):
    """The block is displaced by a swing through it with free_motion on as with it off, and the
    arm ends within the settling tolerance of where the fully simulated arm ends."""
    body = tall_block_body
    hand = None
    ends, moved = [], []
    for free in (False, True):
        body.p.free_motion = free
        try:
            body.reset_arm(aperture=0.0)
            hand = body.ground_truth().hand_position if hand is None else hand
            body.place_blocks(Placement(((float(hand[0]) + 0.02, float(hand[1])),)))
            q = body.info.rest_q.copy()
            away = q + np.array([0.0, -0.25, 0, 0, 0, 0, 0])
            body.move_through([away, q + np.array([0.25, 0, 0, 0, 0, 0, 0]), away], 0.0)
            moved.append(body.ground_truth().blocks[0].displaced)
            ends.append(body.senses().q)
        finally:
            body.p.free_motion = True
    assert moved == [True, True]
    assert np.max(np.abs(ends[0] - ends[1])) < 2 * body.p.settle_tol


def test_a_picture_of_an_unchanged_scene_is_not_rendered_again(body):
    """The second look at an unchanged scene gives the same images without rendering; any
    change (the arm moved, the marker held) renders anew."""
    body.forget_pictures()  # scenes that earlier tests looked at are in the cache
    body.reset_arm()
    first = body.senses()
    renders = []
    real = body._sync_view  # posing the camera's world: the first step of every rendering
    body._sync_view = lambda: (renders.append(1), real())[1]
    try:
        again = body.senses()
        assert renders == []
        np.testing.assert_array_equal(first.rgb, again.rgb)
        np.testing.assert_array_equal(first.disparity, again.disparity)
        again.rgb[:] = 0  # a percept's arrays are its own
        assert body.senses().rgb.any()
        body.hold_marker(True)
        held = body.senses()
        assert len(renders) == 1 and not np.array_equal(held.rgb, first.rgb)
        body.hold_marker(False)
        body.move_through([body.info.rest_q + 0.05], 1.0)
        body.senses()
        assert len(renders) == 2
    finally:
        del body._sync_view


def test_a_picture_of_an_earlier_scene_is_given_again_bit_for_bit(body):
    """Back in a scene exactly as it was a few pictures ago (the rest pose, after the marker
    came and went), the percept comes from the picture cache, and it is the picture a fresh
    rendering gives, bit for bit."""
    body.reset_arm()
    body.senses()
    body.hold_marker(True)
    body.senses()
    body.hold_marker(False)
    n = body.renders
    body.reset_arm()
    again = body.senses()
    assert body.renders == n, "the rest pose's picture was rendered again"
    body.forget_pictures()
    fresh = body.senses()
    assert body.renders == n + 1
    np.testing.assert_array_equal(again.rgb, fresh.rgb)
    np.testing.assert_array_equal(again.disparity, fresh.disparity)


def test_the_physical_world_holds_the_urdf_robot_without_its_pictures(body):
    """Every placement builds the robot again from the URDF read once, without visual shapes
    (it is never rendered), as two articulations: the one each step solves holds every link a
    joint of the arm or fingers moves, and the still branches (Baxter's head and right arm) rest
    in the other.  Together they have the links, masses and collision shapes that loading the
    file gives, each link where the loaded robot at the same joint angles puts it."""
    import sapien

    scene = sapien.Scene()
    loader = scene.create_urdf_loader()
    loader.fix_root_link = True
    loaded = loader.load(str(body._urdf))
    body.reset_arm(aperture=1.0)
    loaded.set_qpos(body._full_q())
    arts = body.sim.get_all_articulations()
    assert arts[0] is body.robot

    def shapes(link):
        return [(type(s).__name__, tuple(np.round(s.local_pose.p, 9)))
                for s in link.get_collision_shapes()]

    want = {l.name: (l.mass, shapes(l)) for l in loaded.get_links()}
    got = {}
    for art in arts:
        for link in art.get_links():
            if link.name in got:  # a carrier of the still branches, in both: shaped in one
                assert not shapes(link) or not got[link.name][1]
                if not shapes(link):
                    continue
            got[link.name] = (link.mass, shapes(link))
            np.testing.assert_allclose(link.entity_pose.to_transformation_matrix(),
                                       loaded.find_link_by_name(link.name).entity_pose.to_transformation_matrix(),
                                       atol=1e-6, err_msg=link.name)
    assert got == want
    moved = {l.name for l in loaded.get_links() if body.layout.moves(l.name)}
    assert moved <= {l.name for l in body.robot.get_links()}
    assert len(arts) == 2 and len(body.robot.get_links()) < len(loaded.get_links()), \
        "Baxter's head and right arm rest apart from the articulation each step solves"
    assert not moved & {l.name for l in arts[1].get_links()}
    def joints(art):
        return [(j.name, j.type, j.get_limits().tolist()) for j in art.get_active_joints()]
    built = [j for art in arts for j in joints(art)]
    assert sorted(built) == sorted(joints(loaded)), "each joint of the file's once, as the file has it"
    assert joints(body.robot) == [j for j in joints(loaded) if j[0] in body.joints]
    assert {*body.layout.arm, *body.layout.fingers} <= set(body.joints)
    assert all(l.entity.find_component_by_type(sapien.render.RenderBodyComponent) is None
               for art in arts for l in art.get_links())
    assert any(l.entity.find_component_by_type(sapien.render.RenderBodyComponent) is not None
               for l in loaded.get_links())

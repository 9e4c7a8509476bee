"""The colour perception against the simulator's segmentation on seeded scenes.

Thresholds (measured on seeds 0..: see benchmarks/bench_perception.py for the figure):
palm IoU is ~1.0 (the marker is the only yellow); object IoU ~1.0 (colours are unique); the hand
IoU is lower (~0.6-0.9) because the agent's hand mask takes robot pixels near the palm (wrist and
fingers), which differs from the link set chosen as ground truth at the mask's fuzzy edge.
"""
from __future__ import annotations

import numpy as np
import pytest

from ppsframework.representation import centre, depth_range, iou, major_axis_vector

PALM_MIN, HAND_MIN, OBJECT_MIN = 0.9, 0.45, 0.9


def _scenes(body, rng, n):
    placements = body.random_placements(rng, n)
    for pl in placements:
        for _ in range(50):
            q = body.info.rest_q + rng.normal(0, 0.06 * body.info.ranges)
            if body.is_safe(q):
                break
        body.reset_arm(q)
        body.place_blocks(pl)
        yield body.senses(), body.ground_truth(with_masks=True)


def test_perception_iou_against_segmentation(body, world, rng):
    body.hold_marker(True)
    per = world.perception
    palms, hands, objs = [], [], []
    for senses, gt in _scenes(body, rng, 6):
        hand = per.hand(senses)
        if gt.masks["marker"].sum() >= 3:
            assert hand is not None
            palms.append(iou(hand.palm, gt.masks["marker"]))
            hands.append(iou(hand.hand, gt.masks["hand"]))
        for o in per.objects(senses):
            truth = gt.masks.get(f"block_{o.label}")
            assert truth is not None, f"perceived object {o.label!r} is not a block"
            objs.append(iou(o.mask, truth))
    assert len(palms) >= 4 and len(objs) >= 12
    assert np.mean(palms) >= PALM_MIN
    assert np.mean(hands) >= HAND_MIN
    assert np.mean(objs) >= OBJECT_MIN


def test_baxters_own_colours_are_the_colour_perceptions_thresholds():
    """Baxter's ``self_colors`` select exactly the pixels the colour perception's own robot
    thresholds select (so that moving them to the body changed no mask), on every hue,
    saturation and value."""
    from types import SimpleNamespace

    from ppsframework.plugins.bodies.baxter import baxter_layout
    from ppsframework.plugins.perception.color import ColorParams, ColorPerception

    h, s, v = np.meshgrid(np.arange(180), np.arange(0, 256, 3), np.arange(0, 256, 5), indexing="ij")
    hsv = np.stack([h, s, v], -1).astype(np.uint8)
    own = ColorPerception(ColorParams(), SimpleNamespace(self_colors=baxter_layout().self_colors))
    theirs = ColorPerception(ColorParams())
    assert np.array_equal(own.robot_mask(hsv), theirs.robot_mask(hsv))
    assert 0.05 < own.robot_mask(hsv).mean() < 0.6


def test_the_pandas_hand_is_found_by_its_own_colours():
    """The Panda is white and grey: by its ``self_colors`` the hand mask takes its fingers and
    hand housing around the palm, against the segmentation, and the gripper vector points from
    the housing to the palm, down towards the table at rest."""
    from hydra.core.global_hydra import GlobalHydra

    from ppsframework.world import build_world
    from tests.conftest import compose

    GlobalHydra.instance().clear()
    cfg = compose(["body=panda"])
    GlobalHydra.instance().clear()
    w = build_world(cfg)
    try:
        body, rng = w.body, np.random.default_rng(2)
        body.hold_marker(True)
        rest = w.perception.hand(body.senses())
        assert rest is not None and rest.hand.sum() > 3 * rest.palm.sum()
        assert rest.g[1] > 0, "at rest the fingers point down, which is down the image"
        hands = []
        for senses, gt in _scenes(body, rng, 4):
            hand = w.perception.hand(senses)
            if gt.masks["marker"].sum() >= 3 and hand is not None:
                hands.append(iou(hand.hand, gt.masks["hand"]))
        assert len(hands) >= 3 and np.mean(hands) >= HAND_MIN
    finally:
        w.body.close()


def test_no_hand_without_marker(body, world):
    assert world.perception.hand(body.senses()) is None


def test_hand_representation_is_consistent(body, world):
    body.hold_marker(True)
    h = world.perception.hand(body.senses())
    assert h is not None
    assert np.all(h.hand[h.palm]), "the hand mask includes the palm"
    assert h.d_palm[0] <= h.c_palm[2] <= h.d_palm[1]
    np.testing.assert_allclose(h.g, h.c_palm - h.c_hand)


def test_helpers_on_small_examples():
    m = np.zeros((6, 8), bool)
    m[1:5, 3] = True
    d = np.tile(np.arange(6, dtype=float)[:, None], (1, 8))
    d[2, 3] = np.nan
    np.testing.assert_allclose(depth_range(d, m), [1.0, 4.0])
    np.testing.assert_allclose(centre(m, d), [3.0, 2.5, (1 + 3 + 4) / 3])
    o = major_axis_vector(m, d)
    assert abs(o[0]) < 1e-9 and o[1] < 0 and o[2] < 0, "points up the image, nearer rows below"
    assert iou(m, m) == 1.0 and iou(m, ~m) == 0.0 and iou(m & False, m & False) == 0.0
    assert np.all(np.isnan(depth_range(d, np.zeros_like(m))))


def test_bad_hue_class_rejected():
    from ppsframework.plugins.perception.color import ColorParams, ColorPerception

    with pytest.raises(ValueError, match=r"hue_classes\.bad = \[90, 200\]"):
        ColorPerception(ColorParams(hue_classes={"bad": [90, 200]}))

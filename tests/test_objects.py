"""The learned grasp on other objects (grasp_objects, issue 21): scenes swapped in and out of the
world, placements for each object, a generalisation table, and bad input refused before work."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from omegaconf import OmegaConf

from ppsframework.config import ConfigError
from ppsframework.plugins import build_plugin_manager


@pytest.mark.parametrize("params, message", [
    ({"objects": ["cylindre"]}, r"scene 'cylindre': no such scene; allowed: .*cylinder"),
    ({"objects": ["three_blocks"]}, r"scene 'three_blocks' has 3 objects; allowed: scenes of one object"),
    ({"objects": ["cylinder", "cylinder"]}, r"allowed: distinct scene names"),
    ({"keep_learning": True}, r"keep_learning = True; allowed: False"),
])
def test_bad_objects_are_refused_naming_what_is_allowed(params, message):
    base = {"approach": "cosine", "approach_from": "compare_tie_breaks", "wrist": True, "wrist_from": "wrist_search"}
    with pytest.raises((ConfigError, ValueError), match=message):
        build_plugin_manager().create("stage", "grasp_objects", {**base, **params})


def test_a_scene_swap_puts_the_objects_on_the_table_and_back(body, world):
    """set_scene replaces the blocks (another shape is seen: a 6 cm block shows more pixels
    than the 4 cm one at the same place), and use_scene(None) puts the run's own back."""
    from ppsframework.body import Placement
    from ppsframework.curriculum import Experimenter
    from ppsframework.world import load_scene

    ex = Experimenter(body, world.scene)
    xy = body.random_placements(np.random.default_rng(5), 1, 1)[0].xy[:1]
    sizes = {}
    for name in ("one_block", "block_6cm", "cylinder"):
        ex.use_scene(load_scene(name))
        body.place_blocks(Placement(xy))
        objs = world.perception.objects(body.senses())
        assert [o.label for o in objs] == ["green"], name
        sizes[name] = int(objs[0].mask.sum())
        gt = body.ground_truth()
        assert len(gt.blocks) == 1 and not gt.blocks[0].displaced and gt.blocks[0].on_table
    assert sizes["block_6cm"] > 1.2 * sizes["one_block"]
    ex.use_scene(None)
    assert body.scene_cfg == world.scene and len(body.blocks) == len(world.scene.blocks)


@pytest.mark.slow
def test_grasp_objects_on_a_finished_run_adds_a_generalisation_table(tiny_run, tmp_path):
    """Appended to a finished tiny run, only grasp_objects runs: two trials on each of two
    objects, recorded by object, summed in the table; the earlier records are untouched."""
    from hydra.core.global_hydra import GlobalHydra

    from ppsframework.curriculum import run_curriculum
    from ppsframework.world import build_world
    from tests.conftest import compose

    d = tmp_path / "run"
    shutil.copytree(tiny_run, d)
    GlobalHydra.instance().clear()
    cfg = compose(["curriculum=tiny"])
    GlobalHydra.instance().clear()
    stages = OmegaConf.to_container(cfg.curriculum.stages)
    stages["grasp_objects"] = {"type": "grasp_objects", "params": {
        "approach": "cosine", "preshape": True, "wrist": True, "offset": True, "trials": 2,
        "objects": ["one_block", "block_6cm"], "aperture_from": "aperture_sweep",
        "approach_from": "compare_tie_breaks", "wrist_from": "wrist_search", "fine_from": "fine_tune"}}
    cfg.curriculum.stages = stages
    before = {p.name: p.read_bytes() for p in (d / "records").glob("*.jsonl")}
    holder = {}
    plugins = build_plugin_manager()

    def make_world():
        holder["w"] = build_world(cfg, plugins)
        return holder["w"]

    try:
        out = run_curriculum(cfg, d, plugins, make_world, log=lambda m: None)
        assert holder["w"].body.scene_cfg == holder["w"].scene, "the run's own scene is back"
    finally:
        if "w" in holder:
            holder["w"].body.close()
    table = out["stages"]["grasp_objects"]["generalisation"]
    assert list(table) == ["one_block", "block_6cm"]
    assert all(row["trials"] == 2 for row in table.values())
    recs = [json.loads(x) for x in (d / "records" / "grasp_objects.jsonl").read_text().splitlines()]
    assert [r["object"] for r in recs] == ["one_block", "one_block", "block_6cm", "block_6cm"]
    assert sum(r["observed"]["grasp"] for r in recs) == sum(row["grasp"] for row in table.values())
    assert all({p.name: p.read_bytes() for p in (d / "records").glob("*.jsonl") if p.name in before}[k] == v
               for k, v in before.items())

"""Every Python example in docs/ runs, and does what the text around it says."""
from __future__ import annotations

import json
import re
import sys
import types
from types import SimpleNamespace

import numpy as np
import pytest

from ppsframework.plugin_manager import build_plugin_manager
from tests.conftest import ROOT


def _examples() -> dict[str, dict]:
    """Each ```python block of docs/*.md, run in a namespace of its own, keyed by the first class
    or function it defines."""
    out = {}
    for doc in sorted((ROOT / "docs").glob("*.md")):
        for block in re.findall(r"```python\n(.*?)```", doc.read_text(), re.S):
            name = re.search(r"^(?:class|def) (\w+)", block, re.M).group(1)
            module = types.ModuleType(f"docs_example_{name}")  # a module, as a plugin's would be
            sys.modules[module.__name__] = module
            exec(compile(block, f"{doc.name}:{name}", "exec"), module.__dict__)
            out[name] = module.__dict__
    return out


EXAMPLES = _examples()


def test_every_example_in_docs_is_tested_here():
    assert set(EXAMPLES) == {"DepthGap", "BumpRateParams", "create_my_reach", "StopAfter", "grasp_from_file",
                             "nodes_that_failed", "LargeObjectsParams", "NarrowBaxterParams"}


def test_trace_example_reads_the_nodes_that_failed(tmp_path):
    from ppsframework.actions.trees import TickTrace
    import py_trees

    root = py_trees.composites.Selector("Pick", memory=False, children=[
        py_trees.behaviours.Failure("First"), py_trees.behaviours.Success("Second")])
    tracer = TickTrace(root)
    root.tick_once()
    for node in root.iterate():
        tracer.run(node)
    tracer.end_tick()
    (tmp_path / "records").mkdir()
    (tmp_path / "records" / "s.jsonl").write_text(json.dumps({"i": 0, "trace": tracer.as_record()}) + "\n")
    assert EXAMPLES["nodes_that_failed"]["nodes_that_failed"](tmp_path, "s", 0) == ["First"]


def test_feature_example_is_evaluated_with_the_built_in_features():
    from ppsframework.features import Situation, features_of_kind
    from tests.test_graph import linear_graph

    plugins = build_plugin_manager([EXAMPLES["DepthGap"]["DepthGapPlugin"]()])
    centre = features_of_kind(plugins, "centre")
    assert {"f_depth_gap", "f_c", "f_d"} <= set(centre)
    graph = linear_graph(30)[0]
    s = Situation(np.zeros((120, 160), bool), np.array([10.0, 12.0]), np.array([80.0, 60.0, 11.0]))
    np.testing.assert_allclose(centre["f_depth_gap"](graph, s), centre["f_d"](graph, s))


def test_stage_example_summarises_another_stages_records_and_is_checked_before_work(tmp_path):
    from ppsframework.config import ConfigError
    from ppsframework.curriculum import plan_run
    from tests.test_curriculum import _cfg

    ns = EXAMPLES["BumpRateParams"]
    plugins = build_plugin_manager([ns["BumpRatePlugin"]()])
    stage = plugins.create("stage", "bump_rate", {"from_stage": "reach_test"})
    (tmp_path / "records").mkdir()
    from tests.test_learning import Observed, Truth, trial

    recs = [trial(i=k, observed=Observed(bump_final=k < 3), truth=Truth(bump=k < 4)).to_json() for k in range(4)]
    (tmp_path / "records" / "reach_test.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    out = stage.run(SimpleNamespace(run_dir=tmp_path, name="my_rate"))
    assert out == {"trials": 4, "bump_rate": 0.75, "true_bump_rate": 1.0}
    with pytest.raises(ConfigError, match=r"bump_rate.params.min_trials = 0; allowed: >= 1"):
        plugins.create("stage", "bump_rate", {"min_trials": 0})
    # in a curriculum, its from_stage must be an earlier stage
    cfg = _cfg([{"name": "my_rate", "type": "bump_rate", "params": {"from_stage": "reach_test"}}])
    with pytest.raises(ConfigError, match="from_stage = 'reach_test' names no earlier stage"):
        plan_run(cfg, plugins)


def test_skill_example_builds_a_tree_of_the_registered_leaves(tmp_path):
    import py_trees

    root = EXAMPLES["create_my_reach"]["create_my_reach"](tmp_path)
    assert isinstance(root, py_trees.composites.Sequence) and root.name == "MyReach"
    names = [c.name for c in root.children]
    assert names == ["ObserveScene", "SelectTarget", "SelectCandidates", "Nearest", "OffsetTarget", "Correct",
                     "PlanPath", "ActAndClassify"]
    tail = [n for n in root.iterate() if n.name == "RetryIfOccluded"]
    assert len(tail) == 1 and isinstance(tail[0], py_trees.behaviours.Success)  # retries="0": none
    assert "OffsetTarget" not in [c.name for c in EXAMPLES["create_my_reach"]["create_my_reach"](tmp_path, False).children]


def test_monitor_example_stops_the_forward_motion_in_parallel():
    import py_trees

    from ppsframework.actions import behaviours as b
    from ppsframework.actions.trees import run_tree
    from tests.test_graph import linear_graph
    from tests.test_trees import ScriptedAgent, _services

    ns = EXAMPLES["StopAfter"]
    g, _ = linear_graph(300, seed=7)
    root = py_trees.composites.Sequence("Explore", memory=True, children=[
        b.ObserveScene("ObserveScene"), b.ChooseFinalNode("RandomFinalNode", mode="random"),
        b.PlanPath("ShortestPath"), ns["monitored"], b.ReturnHome("ReturnHome")])
    out = run_tree(root, _services(ScriptedAgent(), g, seed=3))
    assert out["forward"]["waypoints"] > 2
    assert out["forward"]["stopped_by"] == "preempted" and out["forward"]["stopped_at"] == 1


def test_xml_example_builds_back_the_same_tree(tmp_path):
    from ppsframework.actions.tree_xml import tree_text
    from ppsframework.actions.trees import create_grasp_tree

    path, loaded = EXAMPLES["grasp_from_file"]["grasp_from_file"](tmp_path)
    assert path.read_text().startswith("<root BTCPP_format=\"4\"")
    assert tree_text(loaded) == tree_text(create_grasp_tree(wrist=True))


def test_perception_example_leaves_out_small_objects(world):
    ns = EXAMPLES["LargeObjectsParams"]
    plugins = build_plugin_manager([ns["LargeObjectsPlugin"]()])
    body = world.body
    body.place_blocks(body.random_placements(np.random.default_rng(0), 1)[0])
    try:
        senses = body.senses()
        everything = plugins.create("perception", "color", {}, body.info).objects(senses)
        assert everything
        areas = sorted(int(o.mask.sum()) for o in everything)
        cut = areas[0] + 1  # leaves out the smallest object seen
        large = plugins.create("perception", "large_objects", {"min_area_px": cut}, body.info)
        assert len(large.objects(senses)) == sum(a >= cut for a in areas) < len(everything)
        colour = plugins.create("perception", "color", {}, body.info)
        assert (large.hand(senses) is None) == (colour.hand(senses) is None)  # the hand as the inner backend sees it
    finally:
        body.place_blocks(None)


def test_body_example_registers_with_its_own_defaults():
    ns = EXAMPLES["NarrowBaxterParams"]
    plugins = build_plugin_manager([ns["NarrowBaxterPlugin"]()])
    params = plugins.params_for("body", "narrow_baxter", {})
    assert params.fovy_deg == 40.0 and params.mesh_ratio == 0.1


@pytest.mark.slow
def test_body_example_builds_a_world_with_the_narrower_camera():
    from ppsframework.config import SceneConfig

    ns = EXAMPLES["NarrowBaxterParams"]
    plugins = build_plugin_manager([ns["NarrowBaxterPlugin"]()])
    body = plugins.create("body", "narrow_baxter", {}, SceneConfig())
    try:
        assert body.info.name == "baxter" and body.senses().rgb.shape == (120, 160, 3)
    finally:
        body.close()

"""What the agent learns, on synthetic data: clusters, group tables, curves, and that a newly
installed feature plugin takes part (and wins when it is better) with no code change."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ppsframework.curriculum import Artifacts, StageContext
from ppsframework.features import FeatureFunction
from ppsframework.hookspecs import hookimpl
from ppsframework.learning import TwoClusters, best_curve, group_table, p_below_k, two_clusters
from ppsframework.plugins import build_plugin_manager
from ppsframework.records import RecordLog
from tests.test_graph import linear_graph


def test_two_clusters_finds_the_rare_low_group():
    rng = np.random.default_rng(0)
    values = np.concatenate([rng.uniform(0.95, 1.0, 280), rng.uniform(0.0, 0.3, 21)])
    c = two_clusters(values)
    assert (c.low_count, c.high_count) == (21, 280)
    assert 0.3 < c.boundary < 0.95 and c.rare_is_low and c.rare_count == 21
    assert c.is_rare(0.1) and not c.is_rare(0.99)
    assert TwoClusters.from_dict(c.as_dict()) == c
    with pytest.raises(ValueError, match="at least 2"):
        two_clusters([1.0])


def test_group_table_and_curves():
    t = group_table([3, 3, 3, 1, 1, 0], [1, 1, 0, 1, 0, 0])
    assert t[3] == {"trials": 3, "bumps": 2, "p": 2 / 3} and t[0]["p"] == 0.0
    c = p_below_k([1.0, 2.0, 3.0, 4.0], [1, 1, 0, 0], [1.5, 2.5, 10])
    assert [x["p"] for x in c] == [1.0, 1.0, 0.5] and [x["trials"] for x in c] == [1, 2, 4]
    assert p_below_k([5.0], [1], [1.0])[0]["p"] is None
    good = [{"k": k, "trials": 5, "p": 0.9} for k in range(3)]
    bad = [{"k": k, "trials": 5, "p": 0.3} for k in range(3)]
    assert best_curve({"a": bad, "b": good}) == "b"


class Oracle(FeatureFunction):
    """Knows the synthetic truth: small exactly where the synthetic bumps are."""

    def __init__(self, kind, truth):
        self.kind = kind
        self.truth = truth

    def __call__(self, graph, situation):
        if self.kind == "centre":
            return np.where(self.truth, 0.0, 100.0)
        return np.where(self.truth, 3, 0)


def _plugin(feature, name):
    class P:
        @hookimpl
        def pps_register_features(self, registry):
            registry.add(name, feature)

    return P()


def _ctx(tmp_path: Path, plugins, graph, name="learn"):
    art = Artifacts(tmp_path)
    art.save_graph(graph)
    return StageContext(name, 5, 0, tmp_path, None, None, None, plugins, None,
                        RecordLog(tmp_path / "records" / f"{name}.jsonl"), art)


def _synthetic_reach_records(tmp_path, graph, truth, rng, stage="reach_candidates"):
    from ppsframework.records import encode_mask

    log = RecordLog(tmp_path / "records" / f"{stage}.jsonl")
    for i in range(60):
        nf = int(rng.integers(graph.n_nodes))
        target = graph.palm.get(int(rng.integers(graph.n_nodes)))
        bump = bool(truth[nf])
        log.append({"i": i, "plan": {"final_node": nf, "path": [graph.home, nf]},
                    "forward": {"stopped_at": 0},
                    "target": {"label": "green", "mask": encode_mask(target), "d_range": [0.0, 9.0],
                               "centre": [80.0, 60.0, 2.0], "o": [0, 0, 0]},
                    "objects": [{"label": "green", "mask": encode_mask(target), "d_range": [0.0, 9.0],
                                 "centre": [80.0, 60.0, 2.0], "o": [0, 0, 0]}],
                    "observed": {"bump_any": bump, "ious": {"green": 0.1 if bump else 1.0}}})
    log.close()


def test_a_new_centre_feature_plugin_takes_part_and_wins(tmp_path):
    from plugins.stages.reach import LearnNearestParams, LearnNearestStage

    graph, _ = linear_graph(200, seed=3)
    rng = np.random.default_rng(0)
    truth = rng.random(graph.n_nodes) < 0.4
    _synthetic_reach_records(tmp_path, graph, truth, rng)
    plugins = build_plugin_manager([_plugin(Oracle("centre", truth), "f_oracle")])
    out = LearnNearestStage(LearnNearestParams()).run(_ctx(tmp_path, plugins, graph))
    curves = out["learned"]["curves"]
    assert set(curves) == {"f_u", "f_v", "f_d", "f_c", "f_oracle"}
    assert out["feature"] == "f_oracle"
    # without the plugin, one of the built-in features is chosen from the same records
    import shutil

    shutil.copytree(tmp_path / "records", tmp_path / "b" / "records")
    out2 = LearnNearestStage(LearnNearestParams()).run(_ctx(tmp_path / "b", build_plugin_manager(), graph))
    assert out2["feature"] in {"f_u", "f_v", "f_d", "f_c"}


def test_a_new_intersection_feature_plugin_takes_part_and_wins(tmp_path):
    from ppsframework.records import write_json_atomic
    from plugins.stages.reach import LearnIntersectionParams, LearnIntersectionStage

    graph, _ = linear_graph(200, seed=4)
    rng = np.random.default_rng(1)
    truth = rng.random(graph.n_nodes) < 0.3
    _synthetic_reach_records(tmp_path, graph, truth, rng, stage="observe_bumps")
    write_json_atomic(tmp_path / "checkpoints" / "observe_bumps.json",
                      {"learned": {"bump_detector": TwoClusters(0.5, 20, 100, 0.1, 1.0).as_dict()}})
    plugins = build_plugin_manager([_plugin(Oracle("intersection", truth), "oracle_b")])
    out = LearnIntersectionStage(LearnIntersectionParams()).run(_ctx(tmp_path, plugins, graph))
    assert set(out["learned"]["tables"]) == {"p_f", "h_f", "s_pf", "oracle_b"}
    assert out["feature"] == "oracle_b" and out["best_p"] == 1.0
    assert out["learned"]["intersection"]["order"][0] == 3
    assert out["learned"]["intersection"]["order"][-1] is None, "the last fallback is any node"

"""Trials that learn from each other (a grasp stage with ``keep_learning``) run side by side and
record what one trial after another records: the wrist examples' query log, and the scheduling
in ``run_trials`` that takes a speculative result only when the examples learned meanwhile would
have answered its queries the same way."""
from __future__ import annotations

import collections
import contextlib
from types import SimpleNamespace

import numpy as np

from ppsframework.choices import ExampleSet, LearnedChoices
from ppsframework.plugins.stages import trials
from ppsframework.records import Observed, TrialRecord, Truth

WRIST = 6


def _example(q, wrist, o=None):
    return {"q": list(map(float, q)), "wrist": float(wrist), **({"o": list(o)} if o is not None else {})}


def test_an_example_set_logs_its_queries_and_knows_when_more_examples_would_change_them():
    base = [_example([0, 0, 0, 0, 0, 0, 0.3], 0.3), _example([1, 1, 1, 1, 1, 1, -0.2], -0.2)]
    ex = LearnedChoices.from_dict({"wrist_examples": base}).wrist_examples
    assert isinstance(ex, ExampleSet)
    q = np.array([0.9, 1.0, 1.0, 1.1, 1.0, 1.0, 2.0])
    assert ex.any()
    assert ex.nearest_roll(q, WRIST) == (1, -0.2, None)
    poses = np.array([[3.0] * 7, [0.1, 0, 0, 0, 0, 0, 5.0]])
    row, distance = ex.nearest_to_poses(poses, WRIST)
    assert row == 1 and np.isclose(distance, 0.1)
    assert [name for name, _args, _answer in ex.consulted] == ["any", "nearest_roll", "nearest_to_poses"]
    assert not ex.read_raw, "the queries do not count as reading the examples otherwise"
    # an example far from both poses changes no answer; one nearer the pose does
    assert ExampleSet.from_dicts(base + [_example([9] * 6 + [1.0], 1.0)]).agrees(ex.consulted)
    assert not ExampleSet.from_dicts(base + [_example([0.9, 1.0, 1.0, 1.1, 1.0, 1.0, 0.0], 0.7)]).agrees(ex.consulted)
    assert not ExampleSet.from_dicts(base + [_example([0.1, 0, 0, 0, 0, 0.01, 0.0], 0.7)]).agrees(ex.consulted)
    # an empty set answers None and nothing; an example then changes that answer
    empty = ExampleSet.from_dicts([])
    assert empty.nearest_roll(q, WRIST) is None and not empty.any()
    assert not ExampleSet.from_dicts(base[:1]).agrees(empty.consulted)
    # by shape: an example seen with another major axis loses to one seen with the target's
    shaped = ExampleSet.from_dicts([_example([0] * 7, 0.1, [10.0, 0, 0]), _example([0.5] * 7, 0.9, [0, 10.0, 0])])
    assert shaped.nearest_roll(np.zeros(7), WRIST, np.array([0, 10.0, 0]), 1.0)[:2] == (1, 0.9)
    list(shaped)
    assert shaped.read_raw, "iterating the examples is a reading the log cannot replay"


def _fake_trial(ctx, i, place, make_tree, learned, p, aperture, scene=None, consulted=None):
    """A trial whose outcome depends on the examples only through a query: the roll of the
    example nearest the placement's pose; it grasps unless i % 3 == 2, teaching that pose."""
    examples = LearnedChoices.from_dict(learned).wrist_examples
    q = np.array(place, float)
    answer = examples.nearest_roll(q, WRIST)
    grasp = i % 3 != 2
    rec = TrialRecord(i, place, aperture, "SUCCESS", None, {"q_corrected": q.tolist(), "wrist": 0.01 * i,
                                                            "nearest": list(answer) if answer else None},
                      None, None, {}, None, Observed(grasp=grasp, outcome="grasp" if grasp else "miss"),
                      Truth(grasp=grasp))
    if consulted is not None:
        consulted.append(None if examples.read_raw else list(examples.consulted))
    return rec.to_json(), None


class _Records:
    def __init__(self):
        self.records = []

    def __len__(self):
        return len(self.records)

    def append(self, rec):
        self.records.append(rec)


def _run(monkeypatch, workers: int):
    monkeypatch.setattr(trials, "one_trial", _fake_trial)
    monkeypatch.setattr(trials, "parallel_calls", lambda ctx, fn, args: (fn(ctx, *a) for a in args))
    rng = np.random.default_rng(3)
    # placements in two clusters: a success in one changes the answers of later trials there
    places = [list(rng.normal(0.0 if k % 4 < 2 else 5.0, 0.3, 7)) for k in range(24)]
    ctx = SimpleNamespace(records=_Records(), workers=workers, extra={},
                          progress=lambda n, initial=0: contextlib.nullcontext(SimpleNamespace(update=lambda k: None)))
    p = SimpleNamespace(aperture=1.0)
    learned = {"wrist_examples": [_example([0.0] * 7, 0.5)]}
    taught = trials.run_trials(ctx, places, None, learned, p,
                               new_examples=lambda r: [] if not r.observed.grasp else
                               [{"q": r.plan["q_corrected"], "wrist": r.plan["wrist"]}])
    return ctx.records.records, taught, ctx.extra.get("worker_cost", collections.Counter())


def test_trials_that_learn_from_each_other_record_side_by_side_what_they_record_one_after_another(monkeypatch):
    one, taught_one, _ = _run(monkeypatch, 1)
    for workers in (2, 3):
        side, taught_side, cost = _run(monkeypatch, workers)
        assert side == one
        assert taught_side == taught_one and len(taught_one) == 16
        assert cost["trials_run_again"] > 0, "some trials began before an example that changed them"
    # each trial saw every success before it: trial i's nearest example is among those
    for rec in one:
        assert rec["plan"]["nearest"] is not None

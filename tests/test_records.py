"""Record files: flushed per record, a crash's partial line dropped on reopening."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from ppsframework.records import (RecordLog, decode_mask, encode_mask, floats, jsonable,
                                  read_records, write_json_atomic)


def test_append_is_visible_on_disk_at_once(tmp_path):
    log = RecordLog(tmp_path / "r.jsonl")
    log.append({"i": 0, "q": np.arange(3.0)})
    assert read_records(tmp_path / "r.jsonl") == [{"i": 0, "q": [0.0, 1.0, 2.0]}]
    log.close()


def test_partial_last_line_is_dropped_and_repaired(tmp_path):
    path = tmp_path / "r.jsonl"
    path.write_text('{"i": 0}\n{"i": 1}\n{"i": 2, "q": [1, 2')
    assert [r["i"] for r in read_records(path)] == [0, 1]
    log = RecordLog(path)
    assert [r["i"] for r in log.records] == [0, 1]
    log.append({"i": 2})
    log.close()
    assert [json.loads(x)["i"] for x in path.read_text().splitlines()] == [0, 1, 2]


def test_jsonable_handles_numpy_and_nan():
    out = jsonable({"a": np.float32(1.5), "b": np.array([1.0, np.nan]), "c": np.bool_(True),
                    "d": (np.int64(3),)})
    assert out == {"a": 1.5, "b": [1.0, None], "c": True, "d": [3]}
    np.testing.assert_array_equal(floats([1.0, None]), [1.0, np.nan])


def test_mask_codec_round_trip():
    m = np.zeros((12, 16), bool)
    m[3:7, 2:9] = True
    m[5, 4] = False
    np.testing.assert_array_equal(decode_mask(encode_mask(m), m.shape), m)
    empty = np.zeros((12, 16), bool)
    np.testing.assert_array_equal(decode_mask(encode_mask(empty), m.shape), empty)


def test_atomic_json(tmp_path):
    write_json_atomic(tmp_path / "s.json", {"x": np.float64(2.0)})
    assert json.loads((tmp_path / "s.json").read_text()) == {"x": 2.0}
    assert not list(tmp_path.glob(".*.tmp"))


def test_a_trial_record_reads_back_as_it_was_written(tmp_path):
    from ppsframework.records import Observed, TrialRecord, Truth

    rec = TrialRecord(3, [[0.6, 0.2]], 0.8, "SUCCESS", None, {"final_node": 7, "path": [0, 7]},
                      {"level": 0}, None, {"stopped_at": 1}, None,
                      Observed(bump_any=True, bump_final=True, iou=0.2, outcome="bump", ious={"green": 0.2},
                               other={"my_verdict": "close"}),
                      Truth(bump=True, blocks={"green": {"displaced": True}}), extra={"g_f~o": -1.0})
    log = RecordLog(tmp_path / "r.jsonl")
    log.append(rec.to_json())
    log.close()
    back = TrialRecord.from_json(read_records(tmp_path / "r.jsonl")[0])
    assert back == rec
    assert list(rec.to_json())[-3:] == ["observed", "truth", "g_f~o"], "a stage's own fields come last"
    assert "approach" not in rec.to_json()["truth"], "no aimed pose, no approach truth"


def test_a_record_that_is_not_a_trial_record_is_named():
    from ppsframework.records import RecordFormatError, TrialRecord

    with pytest.raises(RecordFormatError, match=r"record 4 is not a trial record .* no 'status', .*'truth'"):
        TrialRecord.from_json({"i": 4, "placement": [[0, 0]], "aperture": 1.0, "failed_at": None, "plan": {},
                               "candidate_group": None, "target": None, "forward": {}, "grasp_check": None,
                               "observed": {}})


def test_one_codec_writes_and_reads_hand_and_object_representations():
    from ppsframework.records import decode_rep, encode_rep, jsonable
    from ppsframework.representation import HandRep, ObjectRep

    mask = np.zeros((12, 16), bool)
    mask[3:6, 4:9] = True
    hand = HandRep(mask, mask | np.roll(mask, 2, axis=1), np.array([1.0, 2.0]), np.array([0.5, 2.0]),
                   np.array([6.0, 4.0, 1.5]), np.array([7.0, 4.0, 1.2]), np.array([-1.0, 0.0, 0.3]))
    obj = ObjectRep("red", mask, np.array([1.0, np.nan]), np.array([6.0, 4.0, 1.5]), np.array([2.0, 0.0, 0.0]))
    for rep in (hand, obj):
        back = decode_rep(type(rep), json.loads(json.dumps(jsonable(encode_rep(rep)))), mask.shape)
        for f in dataclasses.fields(rep):
            a, b = getattr(rep, f.name), getattr(back, f.name)
            assert (a == b if isinstance(a, str) else np.array_equal(a, b, equal_nan=True)), f.name
    assert list(encode_rep(obj)) == ["label", "mask", "d_range", "centre", "o"]

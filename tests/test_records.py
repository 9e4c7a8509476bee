"""Record files: flushed per record, a crash's partial line dropped on reopening."""
from __future__ import annotations

import json

import numpy as np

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

"""Line-per-record files: each trial appended and flushed as it ends, so a crash loses at most
the trial in flight.  Numpy values are written as plain JSON; masks as a box and base64 bits.

A trial's record (:class:`TrialRecord`) keeps apart what the agent planned (``plan``), what it
observed and concluded (:class:`Observed`) and the experimenter's ground truth (:class:`Truth`,
for evaluation only); on disk it is one JSON object per line, as :meth:`TrialRecord.to_json`
writes it and :meth:`TrialRecord.from_json` reads it back.  Hand and object representations are
written by one codec (:func:`encode_rep`, :func:`decode_rep`).
"""
from __future__ import annotations

import base64
import dataclasses
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ppsframework.masks import bbox


def jsonable(x: Any) -> Any:
    """Numpy scalars and arrays -> Python numbers and lists (NaN -> None), recursively."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return None if not np.isfinite(x) else x
    return x


def floats(x: Any, dtype=float) -> np.ndarray:
    """The inverse of :func:`jsonable` for numeric lists (None -> NaN)."""
    return np.array([np.nan if v is None else v for v in np.ravel(np.array(x, dtype=object))],
                    dtype=dtype).reshape(np.shape(np.array(x, dtype=object)))


def encode_mask(mask: np.ndarray) -> dict:
    b = bbox(mask)
    bits = np.packbits(mask[b[1]:b[3], b[0]:b[2]].ravel())
    return {"box": b.tolist(), "bits": base64.b64encode(bits.tobytes()).decode("ascii")}


def decode_mask(data: dict, shape: tuple[int, int]) -> np.ndarray:
    u0, v0, u1, v1 = data["box"]
    bits = np.frombuffer(base64.b64decode(data["bits"]), np.uint8)
    out = np.zeros(shape, bool)
    out[v0:v1, u0:u1] = np.unpackbits(bits, count=(v1 - v0) * (u1 - u0)).reshape(v1 - v0, u1 - u0)
    return out


def encode_rep(rep: Any) -> dict | None:
    """A hand or object representation (a dataclass of masks, vectors and labels, such as
    ``HandRep`` and ``ObjectRep``) as a record, field by field: a mask (2-D bool array) as its
    box and bits, anything else as it is (numbers become JSON on writing)."""
    if rep is None:
        return None
    out = {}
    for f in dataclasses.fields(rep):
        v = getattr(rep, f.name)
        is_mask = isinstance(v, np.ndarray) and v.dtype == bool and v.ndim == 2
        out[f.name] = encode_mask(v) if is_mask else v
    return out


def decode_rep(cls: type, data: dict | None, shape: tuple[int, int]) -> Any:
    """The inverse of :func:`encode_rep` for the representation class ``cls``: masks of
    ``shape`` (H, W), numeric lists as float arrays (None -> NaN)."""
    if data is None:
        return None
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            raise RecordFormatError(f"a {cls.__name__} record has no {f.name!r} (it has: {', '.join(data)})")
        v = data[f.name]
        if isinstance(v, dict) and "bits" in v:
            kwargs[f.name] = decode_mask(v, shape)
        elif isinstance(v, list):
            kwargs[f.name] = floats(v)
        else:
            kwargs[f.name] = v
    return cls(**kwargs)


class RecordFormatError(ValueError):
    """A record that is not of the expected form (written by another version, or another kind
    of stage)."""


@dataclass(frozen=True)
class Observed:
    """What the agent concluded from its own percepts: a bump anywhere on the trajectory, at the
    final node, the target's IOU, a Palmar bump, a grasp; ``outcome`` is miss | bump |
    palmar_bump | grasp; ``ious`` every initial object's IOU.  ``other``: a classifier's own keys."""

    bump_any: bool = False
    bump_final: bool = False
    iou: float | None = None
    palmar_bump: bool = False
    grasp: bool = False
    outcome: str = "miss"
    ious: dict = field(default_factory=dict)
    other: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Truth:
    """The experimenter's ground truth, for evaluation only: the target displaced (``bump``),
    held off the table (``grasp``), every block's state, and where the aimed pose stood to the
    block (``approach``, when the trial aimed a corrected pose)."""

    bump: bool = False
    grasp: bool = False
    blocks: dict = field(default_factory=dict)
    approach: dict | None = None


_OBSERVED_KEYS = ("bump_any", "bump_final", "iou", "palmar_bump", "grasp", "outcome")
_TRIAL_KEYS = ("i", "placement", "aperture", "status", "failed_at", "plan", "candidate_group", "target",
               "forward", "grasp_check", "observed", "truth")


@dataclass(frozen=True)
class TrialRecord:
    """One trial of a skill (``ppsframework.plugins.stages.trials.run_trials``): index and placement, the
    aperture, how the tree ended (``status``; ``failed_at``, the leaf that failed it), the plan
    (what the leaves chose: nodes, path, poses, features), the candidate group, the target as the
    agent saw it at home (:func:`encode_rep` form), the forward motion, the grasp check, what the
    agent observed and, apart, the truth.  ``extra``: a stage's own fields (a swept value, the
    example a trial tests, ...)."""

    i: int
    placement: Any
    aperture: float
    status: str
    failed_at: str | None
    plan: dict
    candidate_group: dict | None
    target: dict | None
    forward: dict
    grasp_check: dict | None
    observed: Observed
    truth: Truth
    extra: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        """The record as written: its fields in order, then ``extra``'s."""
        obs = self.observed
        observed = {k: getattr(obs, k) for k in _OBSERVED_KEYS}
        observed.update(obs.other)
        observed["ious"] = obs.ious
        truth = {"bump": self.truth.bump, "grasp": self.truth.grasp, "blocks": self.truth.blocks}
        if self.truth.approach is not None:
            truth["approach"] = self.truth.approach
        out = {k: getattr(self, k) for k in _TRIAL_KEYS[:-2]}
        return {**out, "observed": observed, "truth": truth, **self.extra}

    @classmethod
    def from_json(cls, d: dict) -> "TrialRecord":
        """A record read back; one that is not a trial's (or lacks a field) is an error naming it."""
        missing = [k for k in _TRIAL_KEYS if k not in d]
        if missing:
            raise RecordFormatError(
                f"record {d.get('i', '?')} is not a trial record of ppsframework {_version()}: it has no "
                f"{', '.join(map(repr, missing))} (it has: {', '.join(d)}); a run directory written by "
                "another version (its run.json names it) is read by that version")
        o, t = d["observed"], d["truth"]
        observed = Observed(**{k: o[k] for k in _OBSERVED_KEYS if k in o}, ious=o.get("ious", {}),
                            other={k: v for k, v in o.items() if k not in _OBSERVED_KEYS and k != "ious"})
        truth = Truth(t.get("bump", False), t.get("grasp", False), t.get("blocks", {}), t.get("approach"))
        return cls(**{k: d[k] for k in _TRIAL_KEYS[:-2]}, observed=observed, truth=truth,
                   extra={k: v for k, v in d.items() if k not in _TRIAL_KEYS})

    def target_rep(self, shape: tuple[int, int]):
        """The target as the agent saw it at home (an ``ObjectRep``), or None."""
        from ppsframework.representation import ObjectRep

        return decode_rep(ObjectRep, self.target, shape)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("ppsframework")
    except PackageNotFoundError:
        return "(not installed)"


def trial_records(records: list[dict]) -> list[TrialRecord]:
    """Records as read from a trial stage's file, typed."""
    return [TrialRecord.from_json(r) for r in records]


class RecordLog:
    """Append-only JSON-lines file.  Opening it drops a partial last line left by a crash."""

    def __init__(self, path: str | Path, log: Callable[[str], None] | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.records = self._read_and_repair(log)
        self._f = open(self.path, "a", encoding="utf-8")

    def _read_and_repair(self, log) -> list[dict]:
        if not self.path.exists():
            return []
        raw = self.path.read_bytes()
        out, good_end = complete_records(raw)
        if good_end != len(raw):
            if log is not None:
                log(f"{self.path}: dropped {len(raw) - good_end} bytes after the last complete record "
                    "(a write cut short); that trial runs again")
            with open(self.path, "r+b") as f:
                f.truncate(good_end)
        return out

    def append(self, record: dict) -> None:
        """Write and flush one record; kept in memory as written (plain JSON values), the same
        as a resumed run reads it back."""
        record = jsonable(record)
        self._f.write(json.dumps(record, separators=(",", ":")) + "\n")
        self._f.flush()
        self.records.append(record)

    def __len__(self) -> int:
        return len(self.records)

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()


def read_records(path: str | Path) -> list[dict]:
    """All complete records of a file (a partial last line is ignored, not repaired)."""
    path = Path(path)
    return complete_records(path.read_bytes())[0] if path.exists() else []


def complete_records(raw: bytes) -> tuple[list[dict], int]:
    """The records of every complete line, and the byte offset where they end (a last line
    without its newline, or one that does not parse, is the trial in flight at a crash)."""
    out, good_end = [], 0
    for line in raw.splitlines(keepends=True):
        if not line.endswith(b"\n"):
            break
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            break
        good_end += len(line)
    return out, good_end


def write_json_atomic(path: str | Path, data: Any) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(jsonable(data), indent=2))
    os.replace(tmp, path)

"""Line-per-record files: each trial appended and flushed as it ends, so a crash loses at most
the trial in flight.  Numpy values are written as plain JSON; masks as a box and base64 bits."""
from __future__ import annotations

import base64
import json
import os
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

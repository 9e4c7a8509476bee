"""Compact storage of many small binary masks: a bounding box and bit-packed pixels each.

A 160x120 hand mask is a few hundred pixels inside a small box, so storing the box's bits costs
tens of bytes instead of 2,400 for the whole frame.  Intersection with a target is one vectorised
bounding-box pass followed by an exact bit test on the few masks whose boxes overlap.
"""
from __future__ import annotations

import numpy as np


def bbox(mask: np.ndarray) -> np.ndarray:
    """[u0, v0, u1, v1) of the set pixels; [0, 0, 0, 0] for an empty mask.

    >>> m = np.zeros((4, 5), bool); m[1, 2] = m[2, 3] = True
    >>> bbox(m).tolist()
    [2, 1, 4, 3]
    """
    vs, us = np.nonzero(mask)
    if us.size == 0:
        return np.zeros(4, np.int16)
    return np.array([us.min(), vs.min(), us.max() + 1, vs.max() + 1], np.int16)


class MaskStore:
    """Append-only store of binary masks of one image size."""

    def __init__(self, shape: tuple[int, int]):
        self.shape = (int(shape[0]), int(shape[1]))
        self._boxes: list[np.ndarray] = []
        self._chunks: list[np.ndarray] = []
        self._frozen: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    # -- building ------------------------------------------------------------------------------
    def append(self, mask: np.ndarray | None) -> int:
        """Store ``mask`` (None = empty) and return its index."""
        if mask is None:
            mask = np.zeros(self.shape, bool)
        if mask.shape != self.shape:
            raise ValueError(f"mask shape {mask.shape} differs from the store's {self.shape}")
        b = bbox(mask)
        self._boxes.append(b)
        self._chunks.append(np.packbits(mask[b[1]:b[3], b[0]:b[2]].ravel()))
        self._frozen = None
        return len(self._boxes) - 1

    def _arrays(self):
        if self._frozen is None:
            boxes = np.stack(self._boxes) if self._boxes else np.zeros((0, 4), np.int16)
            sizes = np.array([len(c) for c in self._chunks], np.int64)
            offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
            bits = np.concatenate(self._chunks) if self._chunks else np.zeros(0, np.uint8)
            self._frozen = (boxes, offsets, bits)
        return self._frozen

    @classmethod
    def from_arrays(cls, shape, boxes, offsets, bits) -> "MaskStore":
        store = cls(shape)
        boxes = np.asarray(boxes, np.int16)
        offsets = np.asarray(offsets, np.int64)
        bits = np.asarray(bits, np.uint8)
        if len(offsets) != len(boxes) + 1 or (len(boxes) and offsets[-1] != len(bits)):
            raise ValueError("mask store arrays are inconsistent (boxes, offsets and bits differ)")
        store._boxes = list(boxes)
        store._chunks = [bits[offsets[i]:offsets[i + 1]] for i in range(len(boxes))]
        store._frozen = (boxes, offsets, bits)
        return store

    def arrays(self) -> dict[str, np.ndarray]:
        boxes, offsets, bits = self._arrays()
        return {"boxes": boxes, "offsets": offsets, "bits": bits}

    # -- reading -------------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self._boxes)

    @property
    def boxes(self) -> np.ndarray:
        return self._arrays()[0]

    def nbytes(self) -> int:
        boxes, offsets, bits = self._arrays()
        return boxes.nbytes + offsets.nbytes + bits.nbytes

    def local(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """(box, mask cropped to its box)."""
        boxes, offsets, bits = self._arrays()
        b = boxes[i]
        h, w = int(b[3] - b[1]), int(b[2] - b[0])
        flat = np.unpackbits(bits[offsets[i]:offsets[i + 1]], count=h * w).astype(bool)
        return b, flat.reshape(h, w)

    def get(self, i: int) -> np.ndarray:
        b, m = self.local(i)
        out = np.zeros(self.shape, bool)
        out[b[1]:b[3], b[0]:b[2]] = m
        return out

    def area(self) -> np.ndarray:
        boxes, offsets, bits = self._arrays()
        table = np.unpackbits(np.arange(256, dtype=np.uint8)[:, None], axis=1).sum(1)
        cs = np.concatenate([[0], np.cumsum(table[bits], dtype=np.int64)])
        return cs[offsets[1:]] - cs[offsets[:-1]]

    def intersects(self, target: np.ndarray, candidates: np.ndarray | None = None) -> np.ndarray:
        """Boolean per stored mask (or per index in ``candidates``): shares a pixel with target."""
        boxes = self.boxes
        idx = np.arange(len(boxes)) if candidates is None else np.asarray(candidates, np.int64)
        out = np.zeros(len(idx), bool)
        tb = bbox(target)
        if tb[2] == tb[0] or len(idx) == 0:
            return out
        b = boxes[idx]
        hit = (b[:, 0] < tb[2]) & (tb[0] < b[:, 2]) & (b[:, 1] < tb[3]) & (tb[1] < b[:, 3])
        for k in np.nonzero(hit)[0]:
            box, m = self.local(int(idx[k]))
            out[k] = bool(np.any(m & target[box[1]:box[3], box[0]:box[2]]))
        return out


def hull_polygon(mask: np.ndarray) -> np.ndarray:
    """Convex-hull vertices (k, 2) int16 of the mask's pixel centres; (0, 2) when empty."""
    import cv2

    vs, us = np.nonzero(mask)
    if us.size == 0:
        return np.zeros((0, 2), np.int16)
    pts = np.stack([us, vs], 1).astype(np.int32)
    return cv2.convexHull(pts).reshape(-1, 2).astype(np.int16)


def fill_hull(points: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The filled convex hull of ``points`` (any (k, 2) u, v pixel coordinates) as a mask."""
    import cv2

    out = np.zeros(shape, np.uint8)
    if len(points):
        hull = cv2.convexHull(np.asarray(points, np.int32).reshape(-1, 1, 2))
        cv2.fillConvexPoly(out, hull, 1)
    return out.astype(bool)

"""What the agent learns from its records: the two-cluster bump boundary, conditional bump
probabilities over feature groups, and P(bump | f < k) curves.  Pure functions over arrays."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


CLUSTERINGS = ("kmeans", "mixture")


@dataclass(frozen=True)
class TwoClusters:
    """Two clusters of 1-D values.  ``rare_is_low`` says which side the smaller cluster lies on;
    values below ``boundary`` belong to the low cluster."""

    boundary: float
    low_count: int
    high_count: int
    low_mean: float
    high_mean: float
    method: str = "kmeans"

    @property
    def rare_count(self) -> int:
        return min(self.low_count, self.high_count)

    @property
    def rare_is_low(self) -> bool:
        return self.low_count <= self.high_count

    def is_rare(self, value: float) -> bool:
        """The learned detector: does ``value`` fall in the rare cluster?"""
        return bool(value < self.boundary) if self.rare_is_low else bool(value > self.boundary)

    def as_dict(self) -> dict:
        return {"boundary": self.boundary, "low_count": self.low_count,
                "high_count": self.high_count, "low_mean": self.low_mean,
                "high_mean": self.high_mean, "rare_is_low": self.rare_is_low, "method": self.method}

    @classmethod
    def from_dict(cls, d: dict) -> "TwoClusters":
        return cls(d["boundary"], d["low_count"], d["high_count"], d["low_mean"], d["high_mean"],
                   d.get("method", "kmeans"))


def two_clusters(values, method: str = "kmeans", resolution: float = 0.0) -> TwoClusters:
    """Two clusters of ``values``.

    ``kmeans``: the split of the sorted values with the least summed within-cluster squared
    error; the boundary is the midpoint between the clusters' facing ends.  Where the values
    leave a wide gap that midpoint is arbitrary, and a cluster of identical values (IOU 1 of an
    untouched block in a noise-free picture) takes in values far outside its own spread.
    ``mixture`` starts from that split and models the larger cluster, the usual outcome, as a
    Gaussian (standard deviation at least ``resolution``, the smallest difference the
    measurement can show) and the smaller one, the unusual outcome, as uniform over the range of
    the values (an unusual event can leave any value); the boundary moves to where the two
    share-weighted densities are equal, and values are reassigned until none changes side.

    >>> c = two_clusters([0.0, 0.1, 0.95, 1.0, 1.0, 0.98])
    >>> (c.low_count, c.high_count, round(c.boundary, 3))
    (2, 4, 0.525)
    >>> m = two_clusters([0.0, 0.1, 0.3, 0.84] + [1.0] * 200, "mixture", resolution=0.015)
    >>> (m.low_count, m.high_count, 0.84 < m.boundary < 1.0)
    (4, 200, True)
    """
    if method not in CLUSTERINGS:
        raise ValueError(f"clustering method {method!r}; allowed: {', '.join(CLUSTERINGS)}")
    if not resolution >= 0:
        raise ValueError(f"clustering resolution = {resolution}; allowed: >= 0")
    v = np.sort(np.asarray(values, float))
    n = len(v)
    if n < 2:
        raise ValueError(f"two clusters need at least 2 values, got {n}")
    cs, cs2 = np.cumsum(v), np.cumsum(v * v)
    k = np.arange(1, n)  # low cluster = v[:k]
    low_sse = cs2[k - 1] - cs[k - 1] ** 2 / k
    high_sum = cs[-1] - cs[k - 1]
    high_sse = (cs2[-1] - cs2[k - 1]) - high_sum ** 2 / (n - k)
    split = int(np.argmin(low_sse + high_sse)) + 1
    boundary = float((v[split - 1] + v[split]) / 2)
    if method == "mixture":
        for _ in range(50):
            b = _equal_density_point(v[:split], v[split:], n, resolution)
            if b is None:
                break
            new_split = int(np.searchsorted(v, b, side="left"))
            if not 0 < new_split < n:
                break
            boundary = b
            if new_split == split:
                break
            split = new_split
    low, high = v[:split], v[split:]
    return TwoClusters(boundary, len(low), len(high), float(low.mean()), float(high.mean()), method)


def _equal_density_point(low: np.ndarray, high: np.ndarray, n: int, floor: float) -> float | None:
    """Where the larger cluster's share-weighted Gaussian density falls to the smaller cluster's
    share-weighted uniform density over the values' range, on the side facing the smaller
    cluster (None when it never does)."""
    usual, rare = (high, low) if len(high) >= len(low) else (low, high)
    span = max(float(max(high.max(), low.max()) - min(high.min(), low.min())), 1e-9)
    m, sd = float(usual.mean()), max(float(usual.std()), floor, 1e-9)
    ratio = (len(usual) / n) * span / ((len(rare) / n) * sd * np.sqrt(2 * np.pi))
    if ratio <= 1:
        return None
    half = sd * float(np.sqrt(2 * np.log(ratio)))
    return m - half if usual is high else m + half


def group_table(groups, bumps) -> dict[int, dict]:
    """Per group value: trials, bumps and P(bump | group)."""
    groups = np.asarray(groups)
    bumps = np.asarray(bumps, bool)
    out = {}
    for g in sorted(set(groups.tolist())):
        sel = groups == g
        n, b = int(sel.sum()), int(bumps[sel].sum())
        out[int(g)] = {"trials": n, "bumps": b, "p": b / n if n else 0.0}
    return out


def p_below_k(values, bumps, ks) -> list[dict]:
    """P(bump | value < k) for each k, with the number of trials it rests on."""
    values = np.asarray(values, float)
    bumps = np.asarray(bumps, bool)
    out = []
    for k in ks:
        sel = values < k
        n = int(sel.sum())
        out.append({"k": float(k), "trials": n, "p": float(bumps[sel].mean()) if n else None})
    return out


def best_curve(curves: dict[str, list[dict]], min_trials: int = 3, prefer: tuple[str, ...] = ()) -> str:
    """The feature whose P(bump | f < k) is highest on average over the thresholds where every
    feature has at least ``min_trials`` trials (the paper: f_c is best for all k).  On equal
    means, the higher P at the most selective threshold wins (then the next, ...); features the
    evidence cannot tell apart go by ``prefer`` (see :func:`tied_curves`), never by their names
    unless no preference names one of them."""
    return tied_curves(curves, min_trials, prefer)[0]


def tied_curves(curves: dict[str, list[dict]], min_trials: int = 3, prefer: tuple[str, ...] = ()) -> list[str]:
    """The features that share the best evidence (:func:`best_curve`'s ranking), the chosen
    first: the first of them in ``prefer``, else the first by name (a tie the report names)."""
    names = sorted(curves)
    if not names:
        raise ValueError("no feature curves to choose from")
    n_k = len(curves[names[0]])
    usable = [i for i in range(n_k) if all((curves[f][i]["trials"] or 0) >= min_trials for f in names)]
    if not usable:
        usable = list(range(n_k))

    def evidence(f):
        ps = [curves[f][i]["p"] for i in usable if curves[f][i]["p"] is not None]
        mean = float(np.mean(ps)) if ps else -1.0
        return (mean, *[-1.0 if curves[f][i]["p"] is None else curves[f][i]["p"] for i in usable])

    top = max(evidence(f) for f in names)
    tied = [f for f in names if evidence(f) == top]
    return prefer_first(tied, prefer)


def prefer_first(tied: list, prefer: tuple = ()) -> list:
    """``tied`` with the first of ``prefer`` that is among them moved to the front."""
    for want in prefer:
        if want in tied:
            return [want] + [t for t in tied if t != want]
    return list(tied)


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a success rate (95% for z = 1.96): how far 40 trials pin a
    reliability down, so a run's figure can be read beside the paper's."""
    if trials <= 0:
        raise ValueError(f"trials = {trials}; allowed: >= 1")
    if not 0 <= successes <= trials:
        raise ValueError(f"successes = {successes}; allowed: 0 to trials ({trials})")
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * np.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    return float(max(0.0, centre - half)), float(min(1.0, centre + half))

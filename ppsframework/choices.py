"""What earlier stages learned, as the leaves of a skill read it: :class:`LearnedChoices`, typed
and read by attribute (``learned.approach.cosine``), built from the plain form stages write in
their checkpoints (``learned`` of a summary: JSON objects keyed as the paper names them, e.g.
``"g_f~o"``) by :meth:`LearnedChoices.from_dict`, the one codec between the two.

A third party's own choices (keys this module does not know) travel in ``extra``, untouched.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ppsframework.body import without_joint
from ppsframework.learning import TwoClusters


@dataclass(frozen=True)
class IntersectionRule:
    """Which nodes are candidates: the intersection feature and its groups in the order tried
    (``None``: any node), with the groups' names (learn_intersection)."""

    feature: str
    order: tuple
    names: tuple = ()


@dataclass(frozen=True)
class SelectionRule:
    """Which candidate is the final node: the one with the smallest value of ``feature``
    (learn_nearest)."""

    feature: str


def gripper_vector(value, what: str) -> tuple | None:
    """``value`` as a gripper vector (u, v, d): three finite numbers, its image part (u, v) not
    zero; None stays None.  ``what`` names the field in the error."""
    if value is None:
        return None
    try:
        v = np.asarray(value, float)
    except (TypeError, ValueError):
        v = np.zeros(0)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or not np.linalg.norm(v[:2]) > 0:
        raise ValueError(f"{what} = {value!r}; allowed: a gripper vector (u, v, d) of three finite "
                         "numbers, (u, v) not both zero; or none")
    return tuple(float(x) for x in v)


@dataclass(frozen=True)
class ApproachRule:
    """How a grasp approaches (learn_cosine, compare_approaches): the cosine C(g_f, o) the
    gripper vector makes with the target's major axis (``"g_f~o"``), the one with the palm's
    final motion (``"g_f~m_pf"``), whether to pre-shape and by how long a move back along g_f
    (image px), the tie-break among near-equal candidates and the cosine band it applies in;
    ``along`` (beyond the paper), a gripper vector (u, v, d) to approach along instead of the
    cosine: the candidate whose g_f reaches furthest along it in the image."""

    cosine: float
    cosine_to_motion: float | None = None
    preshape: bool | None = None
    preshape_length: float | None = None
    tie_break: str = "cosine"
    band: float | None = None
    along: tuple | None = None

    def __post_init__(self):
        object.__setattr__(self, "along", gripper_vector(self.along, "learned approach along"))

    _KEYS = {"cosine": "g_f~o", "cosine_to_motion": "g_f~m_pf"}

    @classmethod
    def from_dict(cls, d: Mapping) -> "ApproachRule":
        names = {f.name for f in dataclasses.fields(cls)}
        keys = {cls._KEYS.get(n, n): n for n in names}
        unknown = set(d) - set(keys)
        if unknown:
            raise ValueError(f"learned approach: unknown key(s) {', '.join(sorted(unknown))}; allowed: "
                             f"{', '.join(sorted(keys))}")
        if "g_f~o" not in d:
            raise ValueError("learned approach has no 'g_f~o' (the cosine rule)")
        return cls(**{keys[k]: v for k, v in d.items()})


@dataclass(frozen=True)
class ObstacleRule:
    """Which motions keep off an obstacle (learn_obstacles, beyond the paper): the intersection
    groups (``ppsframework.features.GROUP_NAMES``: 3 mask and depth, 2 mask only, 1 depth only)
    of a swept edge or a final hand with an obstacle that are left out of a plan, in the order
    they are given up when no plan keeps off them all (the least likely to bump an obstacle
    first)."""

    exclude: tuple
    names: tuple = ()

    def __post_init__(self):
        bad = [g for g in self.exclude if g not in (1, 2, 3)]
        if bad:
            raise ValueError(f"learned obstacles exclude = {list(self.exclude)}; allowed: groups 1, 2, 3 "
                             "(depth only, mask only, mask and depth)")


@dataclass(frozen=True)
class ShapeApproach:
    """An approach learned for objects seen one way (practice_objects, beyond the paper): the
    mean major-axis vector o of the object it was learned on, as the agent saw it, and the
    cosine C(g_f, o) that grasped it most, or, where approaching along a gripper vector grasped
    it more (``along``, see :class:`ApproachRule`), that vector; a target takes the approach of
    the entry whose o is nearest its own."""

    o: np.ndarray
    cosine: float
    name: str = ""
    along: tuple | None = None

    def __post_init__(self):
        what = f"learned approach of {self.name or 'a shape'}: along"
        object.__setattr__(self, "along", gripper_vector(self.along, what))


DEFAULT_OBSTACLE_RULE = ObstacleRule((3,), ("mask and depth",))
"""With nothing learned: keep off what meets an obstacle in mask and depth."""


@dataclass(frozen=True)
class WristExample:
    """A past success: q*_f (all joints), the wrist roll it was made with and, where known, the
    target's major-axis vector o as the agent saw it then (for a choice by shape)."""

    q: np.ndarray
    wrist: float
    o: np.ndarray | None = None


class ExampleSet(tuple):
    """The wrist examples (:class:`WristExample`) a trial's leaves read, and what they asked of
    them.  The leaves ask through the two queries below, each logged with its arguments and
    answer (``consulted``); any other reading of the examples (iteration, length, an item) is
    marked (``read_raw``).  With that log, :meth:`agrees` says whether a trial run with these
    examples would have gone the same way with others: the same answer to every query.  That is
    what lets a stage whose successes join the examples run its trials side by side and still
    record what one trial after another records (``run_trials`` with ``new_examples``)."""

    @classmethod
    def from_dicts(cls, examples) -> "ExampleSet":
        """From the checkpoint form ({"q", "wrist", "o"?} each)."""
        return cls(WristExample(np.asarray(e["q"], float), e["wrist"],
                                None if e.get("o") is None else np.asarray(e["o"], float))
                   for e in examples or ())

    @property
    def consulted(self) -> list:
        """The queries asked so far: (name, arguments, answer) each."""
        return self.__dict__.setdefault("_consulted", [])

    @property
    def read_raw(self) -> bool:
        return self.__dict__.get("_raw", False)

    def _mark(self):
        self.__dict__["_raw"] = True

    def __iter__(self):
        self._mark()
        return tuple.__iter__(self)

    def __len__(self):
        self._mark()
        return tuple.__len__(self)

    def __getitem__(self, k):
        self._mark()
        return tuple.__getitem__(self, k)

    def __bool__(self):
        self._mark()
        return self._any()

    def _all(self) -> list:
        return list(tuple.__iter__(self))

    def _logged(self, name: str, args: tuple, answer):
        self.consulted.append((name, args, answer))
        return answer

    def any(self) -> bool:
        """Is there an example at all?"""
        return self._logged("any", (), self._any())

    def _any(self) -> bool:
        return tuple.__len__(self) > 0

    def nearest_to_poses(self, poses: np.ndarray, wrist_joint: int):
        """Over the poses (m, n_joints) and every example, the pose nearest an example's (every
        joint but the wrist roll): (its row, that distance); None with no example."""
        return self._logged("nearest_to_poses", (poses, wrist_joint), self._nearest_to_poses(poses, wrist_joint))

    def _nearest_to_poses(self, poses, wrist_joint):
        examples = self._all()
        if not examples:
            return None
        qs = without_joint(np.array([e.q for e in examples], float), wrist_joint)
        d = np.linalg.norm(without_joint(poses, wrist_joint)[:, None, :] - qs[None], axis=2).min(axis=1)
        return int(np.argmin(d)), float(d.min())

    def nearest_roll(self, q: np.ndarray, wrist_joint: int, o: np.ndarray | None = None, by_shape: float = 0.0):
        """The example nearest pose ``q`` (every joint but the wrist roll; with ``by_shape`` and
        a target's major axis ``o``, plus ``by_shape`` times the distance between o and the
        example's, examples without one left out unless none has one): (its index, its wrist
        roll, that o distance or None); None with no example."""
        return self._logged("nearest_roll", (q, wrist_joint, o, by_shape), self._nearest_roll(q, wrist_joint, o, by_shape))

    def _nearest_roll(self, q, wrist_joint, o, by_shape):
        examples = self._all()
        if not examples:
            return None
        qs = np.array([e.q for e in examples], float)
        d = np.linalg.norm(without_joint(qs, wrist_joint) - without_joint(q, wrist_joint), axis=1)
        dist_o = None
        if by_shape and o is not None and any(e.o is not None for e in examples):
            dist_o = np.array([np.inf if e.o is None else float(np.linalg.norm(e.o - o)) for e in examples])
            d = d + by_shape * dist_o
        k = int(np.argmin(d))
        return k, examples[k].wrist, (float(dist_o[k]) if dist_o is not None else None)

    def agrees(self, consulted: list) -> bool:
        """Would every query of ``consulted`` (another set's log) have had the same answer from
        this set?"""
        return all(getattr(self, "_" + name)(*args) == answer for name, args, answer in consulted)


_KNOWN = ("bump_detector", "intersection", "selection", "approach", "push", "wrist_examples",
          "target_offset", "final_motion_limit", "stop_on_reflex", "aperture", "obstacles",
          "approaches_by_shape", "speed", "min_gripper_length")


@dataclass(frozen=True)
class LearnedChoices:
    """The learned choices a trial's tree may use (every field optional: a stage hands in what
    its skill needs)."""

    bump_detector: TwoClusters | None = None
    """The IOU boundary of a bump (observe_bumps)."""
    intersection: IntersectionRule | None = None
    selection: SelectionRule | None = None
    approach: ApproachRule | None = None
    push: float = 0.0
    """Push-through length in target major-axis lengths (push_sweep; 0: none)."""
    wrist_examples: tuple = ()
    """Past successes (:class:`WristExample`, as an :class:`ExampleSet`) the wrist roll is
    copied from."""
    target_offset: tuple | None = None
    """The aim point's offset (u, v, d) in major-axis lengths (fine_tune)."""
    final_motion_limit: float | None = None
    """Candidates farther than this (px) from the target centre are not chosen (fine_tune)."""
    stop_on_reflex: bool | None = None
    aperture: float | None = None
    obstacles: ObstacleRule | None = None
    """What keeps a motion off the obstacles (learn_obstacles; None: ``DEFAULT_OBSTACLE_RULE``)."""
    approaches_by_shape: tuple = ()
    """Cosines learned per object seen (:class:`ShapeApproach`, practice_objects); empty: the
    approach rule's cosine for every target."""
    speed: float | None = None
    """The fraction of the body's pace a reach's motions go at (speed_sweep, beyond the paper);
    None: the body's own."""
    min_gripper_length: float | None = None
    """Candidates whose gripper vector is seen shorter than this (px, in (u, v, d)) are not
    chosen while a longer one remains (learn_gripper_length, beyond the paper); None: any."""
    extra: Mapping[str, Any] = field(default_factory=dict)
    """Choices of other keys (a third party's own), as their stages wrote them."""

    def __post_init__(self):
        if not isinstance(self.wrist_examples, ExampleSet):  # the form the leaves query
            object.__setattr__(self, "wrist_examples", ExampleSet(self.wrist_examples))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | "LearnedChoices" | None) -> "LearnedChoices":
        """From the checkpoint form ({key: JSON value}; a bump detector may already be a
        :class:`TwoClusters`)."""
        if isinstance(d, LearnedChoices):
            return d
        d = dict(d or {})
        out: dict[str, Any] = {"extra": {k: v for k, v in d.items() if k not in _KNOWN}}
        det = d.get("bump_detector")
        if det is not None:
            out["bump_detector"] = det if isinstance(det, TwoClusters) else TwoClusters.from_dict(det)
        if d.get("intersection"):
            r = d["intersection"]
            out["intersection"] = IntersectionRule(r["feature"], tuple(r["order"]), tuple(r.get("names", ())))
        if d.get("selection"):
            out["selection"] = SelectionRule(d["selection"]["feature"])
        if d.get("approach"):
            out["approach"] = ApproachRule.from_dict(d["approach"])
        if d.get("push") is not None:
            out["push"] = d["push"]
        out["wrist_examples"] = ExampleSet.from_dicts(d.get("wrist_examples"))
        if d.get("target_offset") is not None:
            out["target_offset"] = tuple(d["target_offset"])
        out["approaches_by_shape"] = tuple(ShapeApproach(np.asarray(e["o"], float), float(e["g_f~o"]), e.get("name", ""),
                                                         e.get("along"))
                                           for e in d.get("approaches_by_shape") or ())
        if d.get("obstacles"):
            r = d["obstacles"]
            out["obstacles"] = ObstacleRule(tuple(int(g) for g in r["exclude"]), tuple(r.get("names", ())))
        for key in ("final_motion_limit", "stop_on_reflex", "aperture", "speed", "min_gripper_length"):
            if d.get(key) is not None:
                out[key] = d[key]
        return cls(**out)

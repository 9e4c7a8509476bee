"""The Body protocol: what a world offers the agent (senses, motion, safety) and, separately,
what it offers evaluation (ground truth).

The agent side sees a body only through :class:`AgentView`, which forwards the senses, the motion
primitive and the body's description, and nothing that carries a pose.  Ground truth is reached
through :meth:`Body.ground_truth`, which only evaluation and reports call.
"""
from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import Callable, Iterator, Sequence

import numpy as np

from ppsframework.senses import MoveResult, SafetyVerdict, Senses

#: ``stop_when(index, senses) -> bool`` is asked after each waypoint; True stops the motion.
StopWhen = Callable[[int, Senses], bool]

MOTION_EVENTS = ("waypoint", "reflex", "end")


@dataclass(frozen=True)
class MotionEvent:
    """What one :meth:`Motion.step` brought: ``waypoint`` (waypoint ``index`` reached; its percept
    in ``senses`` when the motion takes percepts), ``reflex`` (on the way to waypoint ``index``
    the beam broke and the fingers closed; the arm is still moving) or ``end`` (the last
    waypoint was reached and nothing stopped the motion there)."""

    kind: str
    index: int
    senses: Senses | None = None


class Motion:
    """A motion through joint-space waypoints, advanced event by event, so that whoever drives it
    (a behaviour tree's leaf, a guard above it, :meth:`Body.move_through`) decides between events
    whether it goes on.

    A body builds one from a generator that moves the arm and yields ``("waypoint", i)`` when
    waypoint ``i`` is reached and ``("reflex", i)`` when the Palmar reflex closes the fingers on
    the way to it, plus three functions of its own: ``senses()`` takes a percept, ``hold()``
    holds the arm where it is while the fingers close (a halt at a reflex event) and ``rest()``
    brings the arm to rest where it stands and returns its joint angles.

    ``percepts``: take a percept at each waypoint (``MotionEvent.senses``); ``record``: keep them
    in the result.
    """

    def __init__(self, events: Iterator[tuple[str, int]], *, senses: Callable[[], Senses],
                 hold: Callable[[], None], rest: Callable[[], np.ndarray], percepts: bool = False,
                 record: bool = False):
        self._events, self._senses, self._hold, self._rest = events, senses, hold, rest
        self.percepts = bool(percepts or record)
        self.record = bool(record)
        self.reached = -1
        self.reflex_fired = False
        self.last_event: MotionEvent | None = None
        self._kept: list[Senses] = []
        self._last: Senses | None = None
        self._result: MoveResult | None = None

    @property
    def done(self) -> bool:
        return self._result is not None

    @property
    def at_reflex(self) -> bool:
        """The motion is running and its last event was the reflex firing."""
        return not self.done and self.last_event is not None and self.last_event.kind == "reflex"

    def step(self) -> MotionEvent:
        """Move on to the next event; after the last waypoint, ``end`` (and the motion is done)."""
        if self.done:
            raise RuntimeError("this motion has ended; start a new one")
        try:
            kind, index = next(self._events)
        except StopIteration:
            self._finish("end", at_reflex=False)
            self.last_event = MotionEvent("end", self.reached, self._last)
            return self.last_event
        if kind == "reflex":
            self.reflex_fired = True
            event = MotionEvent("reflex", index)
        elif kind == "waypoint":
            self.reached = index
            s = self._senses() if self.percepts else None
            if s is not None:
                self._last = s
                if self.record:
                    self._kept.append(s)
            event = MotionEvent("waypoint", index, s)
        else:
            raise ValueError(f"motion event {kind!r}; allowed: waypoint, reflex")
        self.last_event = event
        return event

    def halt(self, reason: str) -> MoveResult:
        """Stop here: at a reflex event the arm holds where it is while the fingers close, at a
        waypoint it stays there.  ``reason`` becomes the result's ``stopped_by``."""
        if self.done:
            return self._result
        at_reflex = self.at_reflex
        if at_reflex:
            self._hold()
        self._finish(reason, at_reflex)
        return self._result

    def _finish(self, stopped_by: str, at_reflex: bool) -> None:
        self._events.close()
        q_end = self._rest()
        if at_reflex and self.percepts:
            self._last = self._senses()
        self._result = MoveResult(self.reached, stopped_by, self.reflex_fired, q_end, self._kept, self._last)

    def result(self) -> MoveResult:
        if self._result is None:
            raise RuntimeError("the motion is still running; step() it to its end or halt() it")
        return self._result


def drive(motion: Motion, *, stop_on_reflex: bool, stop_when: StopWhen | None = None) -> MoveResult:
    """Run ``motion`` to its end: halted (``reflex``) when the reflex fires and
    ``stop_on_reflex``, or (``callback``) at the first waypoint where ``stop_when`` says so."""
    while not motion.done:
        event = motion.step()
        if event.kind == "reflex" and stop_on_reflex:
            motion.halt("reflex")
        elif event.kind == "waypoint" and stop_when is not None and stop_when(event.index, event.senses):
            motion.halt("callback")
    return motion.result()


def without_joint(q: np.ndarray, joint: int) -> np.ndarray:
    """``q`` (one pose, or poses along the last axis) without joint ``joint``."""
    return np.delete(np.asarray(q), joint, axis=-1)


@dataclass(frozen=True)
class BodyInfo:
    """A body's self-description: everything the agent may know about its own body.

    joint_names: the arm's joints, in the order of ``Senses.q``.
    limits: (n_joints, 2) lower and upper limits (rad).
    rest_q: the rest pose, from which babbling starts (hand in view).
    image_size: (width, height) of the camera images.
    wrist_joint: the index in ``Senses.q`` of the distal wrist-roll joint, the one a grasp turns
        to set the fingers' line across the object (the paper's last joint).
    intrinsics: the camera's 3x3 pinhole matrix K (pixels), as its datasheet gives it; None
        when the body does not say.
    disparity_baseline: the depth sensor's baseline b (m): ``Senses.disparity`` is
        d = K[1, 1] * b / z for a depth z (m) along the optical axis; None when not so.
    self_colors: the colours of the robot's own surfaces in its camera's RGB images, as boxes
        ``((h_lo, h_hi), (s_lo, s_hi), (v_lo, v_hi))`` in OpenCV's HSV (H 0..179, S and V
        0..255), bounds included: what the robot's paint is, as a datasheet says (Baxter: red,
        black and grey; the Panda: white and dark grey), for a perception that finds the hand
        by colour.  None when the body does not say.
    """

    name: str
    joint_names: tuple[str, ...]
    limits: np.ndarray
    rest_q: np.ndarray
    image_size: tuple[int, int]
    wrist_joint: int = -1
    intrinsics: np.ndarray | None = None
    disparity_baseline: float | None = None
    self_colors: tuple[tuple[tuple[int, int], tuple[int, int], tuple[int, int]], ...] | None = None

    def depth(self, disparity: np.ndarray) -> np.ndarray:
        """Depth z (m) along the optical axis from a disparity image (NaN where none)."""
        if self.intrinsics is None or not self.disparity_baseline:
            raise ValueError(f"{self.name}: the body gives no camera intrinsics and disparity "
                             "baseline, so depth cannot be recovered from disparity")
        with np.errstate(divide="ignore", invalid="ignore"):
            return float(self.intrinsics[1, 1]) * self.disparity_baseline / np.asarray(disparity, float)

    def __post_init__(self):
        if not -len(self.joint_names) <= self.wrist_joint < len(self.joint_names):
            raise ValueError(f"{self.name}: wrist_joint = {self.wrist_joint}; allowed: an index of "
                             f"joint_names ({len(self.joint_names)} joints)")

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def without_wrist(self, q: np.ndarray) -> np.ndarray:
        """``q`` (one pose, or poses along the last axis) without the wrist-roll joint."""
        return without_joint(q, self.wrist_joint)

    @property
    def ranges(self) -> np.ndarray:
        return self.limits[:, 1] - self.limits[:, 0]


@dataclass(frozen=True)
class Placement:
    """Positions (x, y) on the table, in metres, one per block of the scene, in block order."""

    xy: tuple[tuple[float, float], ...]


@dataclass
class BlockTruth:
    name: str
    position: np.ndarray  # (3,) world metres
    quaternion: np.ndarray  # (4,) wxyz
    displaced: bool  # moved beyond the thresholds since the last placement
    displacement_m: float
    rotation_deg: float
    on_table: bool
    held: bool  # touching both fingers and lifted off the table


@dataclass
class GroundTruth:
    """The world's state as the experimenter sees it.  Evaluation and figures only."""

    hand_position: np.ndarray  # (3,) the point between the finger tips, world metres
    blocks: list[BlockTruth] = field(default_factory=list)
    masks: dict[str, np.ndarray] = field(default_factory=dict)  # segmentation of the last image
    table_corners: np.ndarray | None = None  # (4, 3) corners of the table top, world metres
    joints: dict = field(default_factory=dict)  # each arm and finger joint: (position, lower, upper)


class Body(abc.ABC):
    """A world with a robot arm, a gripper, a camera, a table and blocks."""

    info: BodyInfo

    #: Whether the arm stops where it is when the Palmar reflex fires, unless the mover says
    #: otherwise (``move_through``'s ``stop_on_reflex``, a tree's reflex guard).
    reflex_stops_arm: bool = True

    # --- agent side -------------------------------------------------------------------------
    @abc.abstractmethod
    def senses(self) -> Senses:
        """Take a percept now."""

    @abc.abstractmethod
    def start_motion(self, waypoints: Sequence[np.ndarray] | np.ndarray, aperture: float, *,
                     percepts: bool = False, record: bool = False, speed: float = 1.0) -> Motion:
        """Start a motion through joint-space waypoints (linear interpolation under PD control),
        advanced by the returned :class:`Motion`'s ``step()``.

        The gripper is driven to ``aperture`` (in [0, 1]) first.  ``speed`` (in (0, 1]) is the
        fraction of the body's own pace the arm moves at (1: as fast as it ever does).  When the
        Palmar reflex fires the fingers close and the motion reports a ``reflex`` event; whether
        the arm then stops is the driver's decision (``Motion.halt``).  Bad waypoints, aperture
        or speed raise before anything moves.  (A caller that needs no other speed passes none,
        so a body written before ``speed`` existed still works there.)
        """

    def move_through(self, waypoints: Sequence[np.ndarray] | np.ndarray, aperture: float, *,
                     record: bool = False, stop_when: StopWhen | None = None,
                     stop_on_reflex: bool | None = None, speed: float | None = None) -> MoveResult:
        """The whole motion in one call: stops early when ``stop_when`` says so, or when the
        Palmar reflex fires and ``stop_on_reflex`` (default: ``reflex_stops_arm``).  With
        ``record`` the percept at each waypoint is returned; ``speed`` as in :meth:`start_motion`
        (None: the body's own pace)."""
        motion = self.start_motion(waypoints, aperture, percepts=stop_when is not None, record=record,
                                   **speed_kwargs(speed))
        stops = self.reflex_stops_arm if stop_on_reflex is None else bool(stop_on_reflex)
        return drive(motion, stop_on_reflex=stops, stop_when=stop_when)

    # --- body's own safety check for babbling (may use the simulator's kinematics) ------------
    @abc.abstractmethod
    def is_safe(self, q: np.ndarray) -> SafetyVerdict:
        """Whether the arm at ``q`` keeps the hand in view, off the table and off the body."""

    # --- experimenter's side -----------------------------------------------------------------
    @abc.abstractmethod
    def hold_marker(self, held: bool) -> None:
        """Put the bright marker block between the fingers (graph building) or take it away."""

    @abc.abstractmethod
    def random_placements(self, rng: np.random.Generator, n: int, n_blocks: int | None = None
                          ) -> list[Placement]:
        """``n`` seeded placements: blocks within view, apart, not occluded at the rest pose."""

    @abc.abstractmethod
    def place_blocks(self, placement: Placement | None) -> None:
        """Put the scene's blocks upright at ``placement`` exactly (None removes them)."""

    def set_scene(self, scene) -> None:
        """Put other objects on the table (a ``SceneConfig``), none of them placed yet
        (experimenter's side: evaluating the learned skills on other objects).  A body that
        cannot raises NotImplementedError (the default)."""
        raise NotImplementedError(f"{self.info.name} cannot change the objects of its scene")

    @abc.abstractmethod
    def reset_arm(self, q: np.ndarray | None = None, aperture: float = 1.0) -> None:
        """Teleport the arm to ``q`` (default: the rest pose), at rest.  Set-up only."""

    @abc.abstractmethod
    def ground_truth(self, with_masks: bool = False) -> GroundTruth:
        """The world's state, for evaluation only; never handed to the agent."""

    def approach_truth(self, q: np.ndarray, block: str) -> dict | None:
        """How the hand at joint angles ``q`` (fingers open) stands to ``block`` as it was
        placed: the point between the finger pads in the block's frame, the finger line's angle
        to the nearest block face, its tilt from horizontal, the gripper axis's tilt from
        straight down, and the room the open pads leave beside the block along the finger line.
        Evaluation only (why grasps fail), never handed to the agent; None when this body cannot
        tell (the default) or the block is not placed."""
        return None

    def close(self) -> None:
        """Release simulator resources."""


class AgentView:
    """The body as the agent may use it: its description, its senses and its motor command."""

    def __init__(self, body: Body):
        self._body = body
        self.info = body.info

    def senses(self) -> Senses:
        return self._body.senses()

    @property
    def reflex_stops_arm(self) -> bool:
        return self._body.reflex_stops_arm

    def start_motion(self, waypoints, aperture: float, *, percepts: bool = False,
                     record: bool = False, speed: float | None = None) -> Motion:
        return self._body.start_motion(waypoints, aperture, percepts=percepts, record=record,
                                       **speed_kwargs(speed))

    def move_through(self, waypoints, aperture: float, *, record: bool = False,
                     stop_when: StopWhen | None = None, stop_on_reflex: bool | None = None,
                     speed: float | None = None) -> MoveResult:
        return self._body.move_through(waypoints, aperture, record=record, stop_when=stop_when,
                                       stop_on_reflex=stop_on_reflex, **speed_kwargs(speed))


def speed_kwargs(speed: float | None) -> dict:
    """``{"speed": speed}`` for a body's motion command, or nothing when ``speed`` is None (the
    body's own pace; a body written before ``speed`` existed then still works)."""
    return {} if speed is None else {"speed": speed}


def check_joint_targets(q: np.ndarray, info: BodyInfo, tol: float = 1e-6) -> np.ndarray:
    """Validate a joint target: right shape, finite, within limits.  Returns it as float array.

    >>> # a NaN in joint 3 raises: ValueError("joint target left_e1 is nan; allowed: [-0.05, 2.618]")
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (info.n_joints,):
        raise ValueError(f"joint target must have shape ({info.n_joints},) for joints "
                         f"{', '.join(info.joint_names)}; got shape {q.shape}")
    for k, name in enumerate(info.joint_names):
        lo, hi = info.limits[k]
        if not np.isfinite(q[k]) or q[k] < lo - tol or q[k] > hi + tol:
            raise ValueError(f"joint target {name} = {float(q[k])!r} is outside its range; "
                             f"allowed: [{lo:.4f}, {hi:.4f}]")
    return q


def check_speed(speed: float) -> float:
    """A motion's speed, a fraction of the body's own pace in (0, 1]."""
    v = float(speed)
    if not np.isfinite(v) or v <= 0.0 or v > 1.0:
        raise ValueError(f"speed = {speed!r} is outside its range; allowed: > 0 and <= 1")
    return v


def check_aperture(aperture: float) -> float:
    a = float(aperture)
    if not np.isfinite(a) or a < 0.0 or a > 1.0:
        raise ValueError(f"aperture = {aperture!r} is outside its range; allowed: [0, 1]")
    return a

"""The Body protocol: what a world offers the agent (senses, motion, safety) and, separately,
what it offers evaluation (ground truth).

The agent side sees a body only through :class:`AgentView`, which forwards the senses, the motion
primitive and the body's description, and nothing that carries a pose.  Ground truth is reached
through :meth:`Body.ground_truth`, which only evaluation and reports call.
"""
from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from ppsframework.senses import MoveResult, SafetyVerdict, Senses

#: ``stop_when(index, senses) -> bool`` is asked after each waypoint; True stops the motion.
StopWhen = Callable[[int, Senses], bool]


@dataclass(frozen=True)
class BodyInfo:
    """A body's self-description: everything the agent may know about its own body.

    joint_names: the arm's joints, in the order of ``Senses.q``.
    limits: (n_joints, 2) lower and upper limits (rad).
    rest_q: the rest pose, from which babbling starts (hand in view).
    image_size: (width, height) of the camera images.
    """

    name: str
    joint_names: tuple[str, ...]
    limits: np.ndarray
    rest_q: np.ndarray
    image_size: tuple[int, int]

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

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


class Body(abc.ABC):
    """A world with a robot arm, a gripper, a camera, a table and blocks."""

    info: BodyInfo

    # --- agent side -------------------------------------------------------------------------
    @abc.abstractmethod
    def senses(self) -> Senses:
        """Take a percept now."""

    @abc.abstractmethod
    def move_through(self, waypoints: Sequence[np.ndarray] | np.ndarray, aperture: float, *,
                     record: bool = False, stop_when: StopWhen | None = None,
                     stop_on_reflex: bool | None = None) -> MoveResult:
        """Move through joint-space waypoints by linear interpolation under PD control.

        The gripper is driven to ``aperture`` (in [0, 1]) first.  With ``record`` the percept at
        each waypoint is returned.  Stops early when ``stop_when`` says so, or when the Palmar
        reflex fires (the fingers close and, if ``stop_on_reflex`` -- default: the body's
        configuration -- the arm stops where it is).
        """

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

    def move_through(self, waypoints, aperture: float, *, record: bool = False,
                     stop_when: StopWhen | None = None, stop_on_reflex: bool | None = None) -> MoveResult:
        return self._body.move_through(waypoints, aperture, record=record, stop_when=stop_when,
                                       stop_on_reflex=stop_on_reflex)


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


def check_aperture(aperture: float) -> float:
    a = float(aperture)
    if not np.isfinite(a) or a < 0.0 or a > 1.0:
        raise ValueError(f"aperture = {aperture!r} is outside its range; allowed: [0, 1]")
    return a

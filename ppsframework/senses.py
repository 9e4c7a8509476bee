"""What crosses the senses boundary: the agent's percepts and the results of its motor commands.

Everything here is what the paper's robot has: joint angles, gripper aperture, an RGB image, a
registered disparity image and a break-beam between the fingers.  Nothing here carries a pose.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Senses:
    """One percept.

    q: joint angles of the arm (rad), shape (n_joints,).
    aperture: gripper opening in [0, 1] (0 closed, 1 fully open), from proprioception.
    rgb: uint8 image, shape (H, W, 3).
    disparity: float32 image, shape (H, W); larger = nearer; the body documents its
        units (Baxter: pixels, f·b/z);
        pixels with no depth reading are NaN.
    beam_broken: the break-beam between the fingers is interrupted.
    """

    q: np.ndarray
    aperture: float
    rgb: np.ndarray
    disparity: np.ndarray
    beam_broken: bool

    @property
    def valid_depth(self) -> np.ndarray:
        """Boolean image of the pixels with a depth reading."""
        return np.isfinite(self.disparity)


@dataclass
class MoveResult:
    """What a motion through joint-space waypoints did.

    reached: index of the last waypoint reached (-1 when stopped before the first).
    stopped_by: "end" (all waypoints reached), "callback" (the caller's stop condition) or
        "reflex" (the Palmar reflex fired and stopped the arm).
    reflex_fired: the beam broke during the motion and the fingers closed.
    senses: the percept at each reached waypoint, when asked for (else empty).
    final: the percept where the motion ended, when any percept was taken (else None).
    q_end: the joint angles where the arm came to rest.
    """

    reached: int
    stopped_by: str
    reflex_fired: bool
    q_end: np.ndarray
    senses: list[Senses] = field(default_factory=list)
    final: Senses | None = None


@dataclass(frozen=True)
class SafetyVerdict:
    """The body's judgement of a proposed pose: ``ok`` or the ``reason`` it is unsafe."""

    ok: bool
    reason: str = ""

    def __bool__(self) -> bool:
        return self.ok


SAFETY_REASONS = ("joint_limit", "out_of_view", "table", "self")

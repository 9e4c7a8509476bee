"""The ``color`` perception backend: masks by colour, as the paper's agent does.

palm mask p   the bright marker colour (the yellow block held between the fingers)
hand mask h   the robot's colours (the body's ``self_colors``: Baxter's red body, black fingers and
              dark grey wrist) connected to the palm and within a radius of it, plus the palm
objects       connected components of saturated colours that are neither the robot's nor the
              marker's, each labelled by its hue class
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from ppsframework.hookspecs import hookimpl
from ppsframework.representation import (HandRep, ObjectRep, Perception, centre, depth_range,
                                         major_axis_vector)
from ppsframework.senses import Senses


@dataclass
class ColorParams:
    """Thresholds in OpenCV HSV (H in 0..179, S and V in 0..255)."""

    marker_hue: list[int] = field(default_factory=lambda: [18, 38])
    marker_min_sat: int = 150
    marker_min_val: int = 120
    robot_red_hue: int = 10
    """Hues within this of 0/180 with enough saturation are the robot's red (these ``robot_*``
    thresholds serve a body that gives no ``BodyInfo.self_colors``)."""
    robot_min_sat: int = 90
    robot_max_val_dark: int = 110
    """Unsaturated pixels darker than this are the robot's black and grey parts."""
    hand_radius_factor: float = 1.5
    """Hand pixels lie within this many palm diameters of the palm."""
    min_palm_px: int = 3
    object_min_sat: int = 110
    object_min_val: int = 50
    object_min_px: int = 6
    hue_classes: dict[str, list[int]] = field(default_factory=lambda: {
        "green": [40, 80], "cyan": [81, 97], "purple": [130, 160]})
    """Object colour classes.  Blue (100..128) is left out: Baxter's wrist range-finder is blue."""


class ColorPerception(Perception):
    def __init__(self, params: ColorParams, body_info=None):
        self.p = params
        self._self_colors = getattr(body_info, "self_colors", None)
        for name, (lo, hi) in params.hue_classes.items():
            if not 0 <= lo <= hi <= 179:
                raise ValueError(f"perception.params.hue_classes.{name} = [{lo}, {hi}]; "
                                 "allowed: 0 <= lo <= hi <= 179")

    def _hsv(self, rgb: np.ndarray) -> np.ndarray:
        return cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2HSV)

    def palm_mask(self, hsv: np.ndarray) -> np.ndarray:
        h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
        lo, hi = self.p.marker_hue
        m = (h >= lo) & (h <= hi) & (s >= self.p.marker_min_sat) & (v >= self.p.marker_min_val)
        return _largest_component(m)

    def robot_mask(self, hsv: np.ndarray) -> np.ndarray:
        """The robot's own colours: the body's ``self_colors`` when it gives them, else the
        ``robot_*`` thresholds."""
        h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
        if self._self_colors:
            out = np.zeros(h.shape, bool)
            for (h0, h1), (s0, s1), (v0, v1) in self._self_colors:
                out |= (h >= h0) & (h <= h1) & (s >= s0) & (s <= s1) & (v >= v0) & (v <= v1)
            return out
        red = ((h <= self.p.robot_red_hue) | (h >= 180 - self.p.robot_red_hue)) & (s >= self.p.robot_min_sat)
        dark = (v <= self.p.robot_max_val_dark) & (s < self.p.object_min_sat)
        return red | dark

    def hand(self, senses: Senses) -> HandRep | None:
        hsv = self._hsv(senses.rgb)
        palm = self.palm_mask(hsv)
        if palm.sum() < self.p.min_palm_px:
            return None
        return hand_around_palm(palm, self.robot_mask(hsv), senses.disparity, self.p.hand_radius_factor)

    def objects(self, senses: Senses) -> list[ObjectRep]:
        hsv = self._hsv(senses.rgb)
        h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
        coloured = (s >= self.p.object_min_sat) & (v >= self.p.object_min_val)
        out = []
        for name, (lo, hi) in sorted(self.p.hue_classes.items()):
            m = coloured & (h >= lo) & (h <= hi)
            n, labels, stats, _ = cv2.connectedComponentsWithStats(m.astype(np.uint8), connectivity=8)
            comps = [k for k in range(1, n) if stats[k, cv2.CC_STAT_AREA] >= self.p.object_min_px]
            comps.sort(key=lambda k: -stats[k, cv2.CC_STAT_AREA])
            for j, k in enumerate(comps):
                mask = labels == k
                label = name if j == 0 else f"{name}_{j}"
                out.append(ObjectRep(label, mask, depth_range(senses.disparity, mask),
                                     centre(mask, senses.disparity),
                                     major_axis_vector(mask, senses.disparity)))
        return out


def hand_around_palm(palm: np.ndarray, pixels: np.ndarray, disparity: np.ndarray,
                     radius_factor: float) -> HandRep:
    """The hand: the palm and the ``pixels`` (the robot's, by whatever rule) connected to it
    within ``radius_factor`` palm diameters of it; with the representation's ranges, centres and
    gripper vector."""
    diam = 2.0 * np.sqrt(palm.sum() / np.pi)
    r = max(2, int(round(radius_factor * diam)))
    near = cv2.dilate(palm.astype(np.uint8), cv2.getStructuringElement(
        cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))) > 0
    candidates = (pixels & near) | palm
    n, labels = cv2.connectedComponents(candidates.astype(np.uint8), connectivity=8)
    keep = np.unique(labels[palm])
    hand = np.isin(labels, keep[keep > 0])
    c_p, c_h = centre(palm, disparity), centre(hand, disparity)
    return HandRep(palm, hand, depth_range(disparity, palm), depth_range(disparity, hand), c_p, c_h,
                   c_p - c_h)


def _largest_component(mask: np.ndarray) -> np.ndarray:
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if n <= 1:
        return np.zeros_like(mask, dtype=bool)
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return labels == k


def make_color(params: ColorParams, body_info=None) -> ColorPerception:
    """Masks by colour: yellow marker palm, robot-coloured hand, saturated-colour objects."""
    return ColorPerception(params, body_info)


@hookimpl
def pps_register_perception(registry) -> None:
    registry.add("color", make_color, params=ColorParams)

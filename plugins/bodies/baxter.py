"""The ``baxter`` body: the real Baxter URDF and meshes (``example-robot-data``) in SAPIEN 3.

Description
    The left arm (7 joints) with its electric gripper moves above a table; the right arm stays
    tucked by drive targets.  A fixed RGB-D camera above the head looks at the table.  A
    break-beam between the finger pads drives a simulated Palmar reflex: when it breaks, the
    fingers close and (by default) the arm stops.  Everything but the names and numbers of the
    robot is :class:`ppsframework.plugins.bodies.sapien_arm.SapienArmBody`.
Randomisations, ground truth
    As every arm body's (``ppsframework.plugins.bodies.sapien_arm``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ppsframework.config import SceneConfig
from ppsframework.hookspecs import hookimpl
from ppsframework.plugins.bodies.sapien_arm import ArmLayout, ArmParams, SapienArmBody, description_dir


def baxter_description_dir() -> Path:
    """The ``baxter_description`` folder shipped by the ``example-robot-data`` wheel."""
    return description_dir("baxter_description", "urdf/baxter.urdf")


_RIGHT = ("right_s0", "right_s1", "right_e0", "right_e1", "right_w0", "right_w1", "right_w2")


@dataclass
class BaxterParams(ArmParams):
    """Parameters of the Baxter world (``conf/body/baxter.yaml``); the rest are
    :class:`~ppsframework.plugins.bodies.sapien_arm.ArmParams`'."""

    rest_q: list[float] = field(default_factory=lambda: [-0.162, -0.67, -0.882, 1.526, 0.755, 1.082, -0.44])
    """The rest pose (left_s0 ... left_w2): hand in view at the table's near left."""
    right_arm_tuck: list[float] = field(default_factory=lambda: [1.0, -2.07, 3.0, 2.55, 0.0, 0.01, 0.0])
    """The right arm's joints (right_s0 ... right_w2), held tucked out of the view."""
    camera_eye: list[float] = field(default_factory=lambda: [0.22, 0.0, 0.88])
    camera_target: list[float] = field(default_factory=lambda: [0.85, 0.25, -0.18])
    table_center: list[float] = field(default_factory=lambda: [0.80, 0.25])
    table_size: list[float] = field(default_factory=lambda: [0.60, 1.10])
    table_top_z: float = -0.18
    n_joints = 7

    def __post_init__(self):
        super().__post_init__()
        if len(self.right_arm_tuck) != len(_RIGHT):
            raise ValueError(f"right_arm_tuck has {len(self.right_arm_tuck)} values; allowed: one per "
                             f"joint of {', '.join(_RIGHT)}")


_TIPS = ("l_gripper_l_finger_tip", "l_gripper_r_finger_tip")


def baxter_layout() -> ArmLayout:
    desc = baxter_description_dir()
    return ArmLayout(
        name="baxter", urdf=desc / "urdf" / "baxter.urdf", srdf=desc / "srdf" / "baxter_manipulation.srdf",
        arm=("left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2"), wrist="left_w2",
        fingers=("l_gripper_l_finger_joint", "l_gripper_r_finger_joint"), finger_signs=(1.0, -1.0),
        finger_open=0.020833, tips=_TIPS,
        # pad boxes from the URDF's collision shapes: 15.9 mm apart closed, 57.7 mm open
        pad_offset=(np.array([0.0, -0.0045, -0.015]), np.array([0.0, 0.0045, -0.015])),
        pad_box_half=np.array([0.021, 0.00325, 0.0185]), pad_gap=(0.0159, 0.0577),
        finger_links=(("l_gripper_l_finger_tip", "l_gripper_l_finger"),
                      ("l_gripper_r_finger_tip", "l_gripper_r_finger")),
        hand_links=("left_wrist", "left_gripper_base_link", "left_gripper", "l_gripper_l_finger",
                    "l_gripper_r_finger", *_TIPS, "left_hand_link", "left_hand_range_link",
                    "left_hand_camera_link", "left_hand_accelerometer_link"),
        gripper_base="left_gripper_base_link", arm_prefixes=("left_", "l_gripper"),
        mounts=("left_arm_mount",), hand_box_prefixes=("l_gripper",),
        # red (hue within 10 of 0, saturated), and the black and grey parts (dark, unsaturated)
        self_colors=(((0, 10), (90, 255), (0, 255)), ((170, 179), (90, 255), (0, 255)),
                     ((0, 179), (0, 109), (0, 110))))


class BaxterBody(SapienArmBody):
    """Baxter's left arm, gripper, reflex and head-mounted-style camera over a table."""

    def __init__(self, params: BaxterParams, scene_cfg: SceneConfig | None = None):
        super().__init__(params, baxter_layout(), scene_cfg)

    def _still_joint_targets(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(_RIGHT, self.p.right_arm_tuck)}


def make_baxter(params: BaxterParams, scene_cfg: SceneConfig | None = None) -> BaxterBody:
    """Baxter (left arm, electric gripper, Palmar reflex) in SAPIEN 3 on the CPU."""
    return BaxterBody(params, scene_cfg)


@hookimpl
def pps_register_bodies(registry) -> None:
    registry.add("baxter", make_baxter, params=BaxterParams)

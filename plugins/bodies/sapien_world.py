"""SAPIEN 3 helpers shared by simulated bodies: the renderer check, cameras, tables, blocks."""
from __future__ import annotations

import numpy as np

from ppsframework.errors import RenderingUnavailableError

VULKAN_HELP = (
    "SAPIEN found no usable Vulkan device. On Debian 12 install Mesa's CPU driver (lavapipe) "
    "version 24.3 or newer from bookworm-backports and the Vulkan loader:\n"
    "  echo 'deb http://deb.debian.org/debian bookworm-backports main' | "
    "sudo tee /etc/apt/sources.list.d/bookworm-backports.list\n"
    "  sudo apt-get update && sudo apt-get install -t bookworm-backports mesa-vulkan-drivers "
    "&& sudo apt-get install libvulkan1\n"
    "(or run scripts/bootstrap.sh, which does this). Bookworm's own 22.x lavapipe lacks "
    "VK_KHR_external_semaphore_fd, which SAPIEN 3 needs."
)


def new_scene(timestep: float):
    """A SAPIEN scene with rendering; a missing Vulkan driver becomes a message that says what
    to install."""
    import sapien

    try:
        scene = sapien.Scene()
    except RuntimeError as exc:  # "failed to find a rendering device"
        raise RenderingUnavailableError(f"{VULKAN_HELP}\n(SAPIEN said: {exc})") from None
    scene.set_timestep(timestep)
    return scene


def look_at_pose(eye, target, up=(0.0, 0.0, 1.0)):
    """SAPIEN camera pose (x forward, y left, z up) at ``eye`` looking at ``target``.

    >>> # look_at_pose((0, 0, 1), (1, 0, 1)).p == [0, 0, 1]; its x axis is (1, 0, 0)
    """
    import sapien

    eye = np.asarray(eye, dtype=float)
    forward = np.asarray(target, dtype=float) - eye
    forward /= np.linalg.norm(forward)
    left = np.cross(up, forward)
    left /= np.linalg.norm(left)
    upv = np.cross(forward, left)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = forward, left, upv, eye
    return sapien.Pose(m)


def camera_intrinsics(width: int, height: int, fovy_deg: float) -> np.ndarray:
    """Pinhole matrix K for square pixels and vertical field of view ``fovy_deg``."""
    fy = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2)
    return np.array([[fy, 0.0, width / 2], [0.0, fy, height / 2], [0.0, 0.0, 1.0]])


def project(points_world: np.ndarray, cam_pose_matrix: np.ndarray, K: np.ndarray):
    """Project world points into the image of a SAPIEN camera: (u, v) pixels and depth (m).

    SAPIEN's camera frame is x forward, y left, z up; image u grows right (-y), v grows down (-z).
    """
    inv = np.linalg.inv(cam_pose_matrix)
    p = np.asarray(points_world, dtype=float).reshape(-1, 3)
    pc = p @ inv[:3, :3].T + inv[:3, 3]
    depth = pc[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 0] * (-pc[:, 1]) / depth + K[0, 2]
        v = K[1, 1] * (-pc[:, 2]) / depth + K[1, 2]
    return np.stack([u, v], axis=1), depth


def set_collision_id(entity_or_link, group_bit: int, collision_id: int) -> None:
    """Put every collision shape in group-2 bit ``group_bit`` with id ``collision_id``: shapes
    sharing both never collide (SAPIEN's rule: g2 overlap and equal low 16 bits of g3)."""
    for shape in entity_or_link.collision_shapes:
        g = shape.get_collision_groups()
        shape.set_collision_groups([g[0], g[1], g[2] | (1 << group_bit), collision_id])

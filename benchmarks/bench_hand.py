"""The simulated hand's figures, to set beside a datasheet's (issue 39): finger travel, the pads'
gap, how fast the reflex closes an empty hand, the most a finger presses with, and the pads'
friction.

The closing is measured as the reflex does it: the hand fully open at rest, no block, the
fingers commanded closed, then physics steps; the opening is read from the finger joints at
each step.  The force is the finger drive's (stiffness times the travel left, a PD drive's
bound), beside the URDF's effort limit.

Usage: ``.venv/bin/python benchmarks/bench_hand.py [BODY ...]`` (default: baxter and
panda).  Prints figures; asserts nothing.
"""
from __future__ import annotations

import sys

import numpy as np


def measure(name: str) -> list[str]:
    from ppsframework.conformance import _body
    from ppsframework.plugins.bodies.sapien_arm import urdf_limits

    body = _body(name)
    try:
        lay, p = body.layout, body.p
        dt = p.timestep
        body.place_blocks(None)
        body.hold_marker(False)
        body.reset_arm(aperture=1.0)
        body._close_fingers()
        opening, speed = [], []
        for _ in range(int(round(2.0 / dt))):  # two seconds
            body._step()
            opening.append(body._aperture())
            speed.append(float(np.abs(body.robot.get_qvel()[body._sim_finger_idx]).max()))
        opening = np.asarray(opening)

        def closed_by(level: float) -> str:
            hit = np.flatnonzero(opening <= 1.0 - level)
            return f"{(hit[0] + 1) * dt:.2f} s" if len(hit) else "not in 2 s"

        mats = {round(float(sh.get_physical_material().static_friction), 3)
                for side in lay.finger_links for link in side
                for sh in body.links[link].get_collision_shapes()}
        joint = lay.fingers[0]

        def urdf_limit(key: str) -> float:
            return float(urdf_limits(lay.urdf, [joint], key)[0])
        return [f"## {name}", "",
                f"- finger travel: 0 … {1000 * lay.finger_open:.1f} mm a finger ({joint}); pads "
                f"{1000 * lay.pad_gap[0]:.1f} … {1000 * lay.pad_gap[1]:.1f} mm apart",
                f"- finger speed: {body._finger_step / dt:.3f} m/s at most (finger_speed "
                f"{p.finger_speed}; the URDF's velocity limit {urdf_limit('velocity')} m/s)",
                f"- closing an empty hand: fastest finger {max(speed):.3f} m/s; 90% closed in {closed_by(0.9)}, "
                f"99% in {closed_by(0.99)}; the arm holds {p.finger_close_steps} steps ({p.finger_close_steps * dt:.2f} s)",
                f"- grip force: at most {p.stiffness * lay.finger_open:.1f} N a finger (stiffness {p.stiffness} N/m "
                f"× the travel); the URDF's effort limit {urdf_limit('effort')} N",
                f"- pads: friction {', '.join(map(str, sorted(mats)))} (static = dynamic), blocks "
                f"{p.block_friction}; PhysX takes the mean of the two", ""]
    finally:
        body.close()


def main(argv: list[str]) -> None:
    names = argv or ["baxter", "panda"]
    for name in names:
        print("\n".join(measure(name)))


if __name__ == "__main__":
    main(sys.argv[1:])

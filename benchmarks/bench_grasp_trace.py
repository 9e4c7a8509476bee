"""What happens to the block in each trial of a grasp or reach stage, from ground truth (issue 39).

Re-runs the trials of one finished stage of a run (the agent itself, from what the run had
learned: ``bench_trial.rerun_stage``; its records are the run's, line for line, when nothing is
changed) and follows the target block through the physics of each trial:

* where the beam's centre stood to the block when something of the robot first touched it
  (``approach_truth``), and the hand's motion then against the line between the pads; for a
  trial whose reflex never fired, why (the beam's line passed beside the block, the fingertips
  came down on its top, a finger struck it off-centre);
* where the beam met the block when the reflex fired, and whether the block was already tilted
  or shifted by then (knocked before the beam broke);
* once the fingers have had their closing time (``finger_close_steps`` after the reflex): what of
  the robot touches the block and where (the hand's body or a finger on its top face, the pads
  on its sides) with the contact forces, the pads' centre below the block's top, and how far
  open the fingers are (a block held between them keeps them apart);
* the outcome: held (ground truth), toppled while the fingers closed, or lost later.

Usage: ``.venv/bin/python benchmarks/bench_grasp_trace.py RUN STAGE [--trials N] [--grip-force N]
[--pad-friction MU] [--aim perceived|jacobian|true|level|aligned|straight] [--cosine C]
[FIELD=VALUE ...]`` (FIELD=VALUE sets a body parameter for the re-run, e.g. ``finger_speed=0.2``
or ``speed_scale=0.3``, except ``stop_on_reflex=true|false``, the stage's own; ``--grip-force``
makes the fingers press a block of the scene's first width with that force in newtons, by their
drive's stiffness; ``--pad-friction`` sets the finger pads' friction;
``--aim`` makes the final pose's correction exact, as ``bench_exact_aim.py`` does; ``--cosine``
replaces the learned approach rule's C(g_f, o), so that the cosine choosers pick other hands).  A
changed body re-runs the same learned policy, so the trials plan as the run's did and meet the
changed hand.  The stage must have been run on the run's final graph (a stage before
``approach_babble`` cannot be re-run; ``bench_replay_reaches.py`` replays such reaches from
their records).  Prints figures; asserts nothing.
"""
from __future__ import annotations

import argparse
import collections
import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_exact_aim import AIMS, install, seen_uvd  # noqa: E402
from bench_trial import rerun_stage  # noqa: E402


#: tilt or shift (deg, mm) of the block when the beam broke that counts as knocked already
KNOCKED = 10.0
#: tilt (deg) at the end of the fingers' closing that counts as toppled
TOPPLED = 20.0


def field_value(text: str):
    """A FIELD=VALUE's value: JSON (numbers, true/false, lists) where it parses, else the text."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def robot_contacts(body, blocks):
    """(robot link entity, block entity, touching points) of each contact now in the physical
    world between the robot and one of ``blocks`` (ground truth, experimenter's side)."""
    ids = {b.per_scene_id for b in blocks if b is not None}
    for c in body.sim.get_contacts():
        a, b = c.bodies[0].entity, c.bodies[1].entity
        if b.per_scene_id in ids:
            a, b = b, a
        if a.per_scene_id not in ids or b.per_scene_id not in body._robot_entity_ids:
            continue
        points = [p for p in c.points if p.separation < 1e-3]
        if points:
            yield b, a, points


class Tracer:
    """Ground truth of the first block during each trial of a re-run stage (experimenter's side:
    it reads the physical world and tells the agent nothing)."""

    def __init__(self, grip_force: float | None, pad_friction: float | None, aim: str | None = None,
                 cosine: float | None = None):
        self.grip_force, self.pad_friction, self.aim, self.cosine = grip_force, pad_friction, aim, cosine
        self.trials: list[dict] = []
        #: the aimed final poses' misses (mm) along the camera's right, up and viewing axes
        self.aimed: list[np.ndarray] = []
        #: (placement, the block's true centre and the aimed beam centre in the image: u, v, d)
        self.aimed_image: list[tuple[list, np.ndarray, np.ndarray]] = []

    def prepare(self, world) -> None:
        body = self.body = world.body
        lay = body.layout
        self._fingers = {n for group in lay.finger_links for n in group} | set(lay.tips)
        self._place, self._step, self._close = body.place_blocks, body._step, body._close_fingers
        body.place_blocks, body._step, body._close_fingers = self.place, self.step, self.close
        self._truth = body.approach_truth
        body.approach_truth = self.aimed_truth  # the trial's own call, on the pose it aimed for
        if self.aim is not None:
            install(body, self.aim)
        if self.cosine is not None:  # the learned approach rule, its C(g_f, o) replaced
            from ppsframework.actions import behaviours

            own_rule = behaviours._CosineChooser.rule
            behaviours._CosineChooser.rule = lambda leaf: dataclasses.replace(own_rule(leaf), cosine=self.cosine)
        if self.grip_force is not None or self.pad_friction is not None:
            new_physics = body._new_physics

            def changed_hand(qpos):
                new_physics(qpos)
                self._change_hand()
            body._new_physics = changed_hand

    def _change_hand(self) -> None:
        import sapien

        body, lay = self.body, self.body.layout
        if self.grip_force is not None:  # the travel left when the pads meet the block
            width = float(body.scene_cfg.blocks[0].size[0])
            x = (width - lay.pad_gap[0]) / (lay.pad_gap[1] - lay.pad_gap[0]) * lay.finger_open
            for name in lay.fingers:
                body.joints[name].set_drive_properties(self.grip_force / x, body.p.damping)
        if self.pad_friction is not None:
            mu = self.pad_friction
            for name in lay.tips:
                for shape in body.links[name].collision_shapes:
                    shape.set_physical_material(sapien.physx.PhysxMaterial(mu, mu, 0.1))

    # ---------------------------------------------------------------- the block, from ground truth
    def _block(self):
        blk = self.body._sim_blocks[0] if self.body._sim_blocks else None
        return None if blk is None or 0 not in getattr(self.body, "_placed_pose", {}) else blk

    def _tilt_shift(self, blk) -> tuple[float, float]:
        rot = blk.pose.to_transformation_matrix()[:3, :3]
        p0, _ = self.body._placed_pose[0]
        return (math.degrees(math.acos(min(1.0, abs(rot[2, 2])))),
                1000 * float(np.linalg.norm(np.asarray(blk.pose.p) - p0)))

    def _link_kind(self, name: str) -> str:
        if name == self.body.layout.gripper_base:
            return "hand"
        return "finger" if name in self._fingers else "arm"

    def _touches(self, blk) -> list[tuple[str, str, float]]:
        """(what of the robot, where on the block, force in N) of each contact with the block."""
        body = self.body
        m = blk.pose.to_transformation_matrix()
        half = np.asarray(body.scene_cfg.blocks[0].size, float) / 2
        out = []
        for other, _, pts in robot_contacts(body, [blk]):
            local = m[:3, :3].T @ (np.mean([np.asarray(p.position) for p in pts], axis=0) - m[:3, 3])
            face = "top" if local[2] > half[2] - 3e-3 else "side"
            force = sum(float(np.linalg.norm(p.impulse)) for p in pts) / body.p.timestep
            out.append((self._link_kind(other.name), face, force))
        return out

    def _motion_to_finger_line(self) -> float | None:
        """The angle (deg) between the hand's motion and the line from one pad to the other: 90
        when the open gap leads, 0 when a finger does."""
        body = self.body
        v = np.asarray(body.links[body.layout.gripper_base].linear_velocity, float)
        a, b = body._pad_faces(body.links)
        line = (b - a) / np.linalg.norm(b - a)
        speed = float(np.linalg.norm(v))
        if speed < 1e-3:
            return None
        return math.degrees(math.acos(min(1.0, abs(float(v @ line)) / speed)))

    def _arm_q(self) -> np.ndarray:
        """The arm's measured joints, within their limits (under contact PhysX lets a joint pass
        its limit by a hair, which the kinematic copy refuses)."""
        limits = np.asarray(self.body.info.limits, float)
        return np.clip(self.body._arm_q(), limits[:, 0], limits[:, 1])

    # ---------------------------------------------------------------- the body's calls, traced
    def place(self, placement):
        out = self._place(placement)
        xy = [list(map(float, p)) for p in placement.xy] if placement is not None else None
        self.trials.append({"xy": xy, "steps": 0, "reflex": None, "closed": None, "first": None})
        return out

    def _trial(self):
        """This trial's trace and its block, or None while no block stands placed."""
        blk = self._block()
        return (self.trials[-1], blk) if self.trials and blk is not None else (None, None)

    def _approach(self) -> dict | None:
        return self._truth(self._arm_q(), self.body.scene_cfg.blocks[0].name)

    def aimed_truth(self, q, block):
        """The trial's ground truth of its aimed pose, and where that pose puts the beam's centre
        against the block's centre as placed, along the camera's axes."""
        out = self._truth(q, block)
        body = self.body
        if out is not None and block == body.scene_cfg.blocks[0].name:
            beam = body._hand_point(body.check_pose(np.asarray(q, float)))
            centre = np.asarray(body._placed_pose[0][0], float)
            ahead, left, up = body._cam_matrix[:3, :3].T  # the camera's axes (SAPIEN: x ahead, y left, z up)
            miss = beam - centre
            self.aimed.append(1000 * np.array([-(miss @ left), miss @ up, miss @ ahead]))
            uvd = seen_uvd(body, np.stack([centre, beam]))
            self.aimed_image.append((self.trials[-1]["xy"] if self.trials else None, uvd[0], uvd[1]))
        return out

    def step(self):
        self._step()
        t, blk = self._trial()
        if t is None:
            return
        t["steps"] += 1
        if t["first"] is None:
            touches = self._touches(blk)
            if touches:
                t["first"] = {"what": touches[0][0], "face": touches[0][1], "step": t["steps"],
                              "approach": self._approach(), "motion_to_line_deg": self._motion_to_finger_line()}
        r = t["reflex"]
        if r is not None and t["closed"] is None and t["steps"] - r["step"] >= self.body.p.finger_close_steps:
            mid = self.body._hand_point(self.body.links)
            m = blk.pose.to_transformation_matrix()
            top = float(self.body.scene_cfg.blocks[0].size[2]) / 2
            tilt, shift = self._tilt_shift(blk)
            t["closed"] = {"tilt": tilt, "shift": shift, "touches": self._touches(blk),
                           "pads_below_top_mm": 1000 * (top - float((m[:3, :3].T @ (mid - m[:3, 3]))[2])),
                           "aperture": self.body._aperture()}

    def close(self):
        self._close()
        t, blk = self._trial()
        if t is not None:
            tilt, shift = self._tilt_shift(blk)
            t["reflex"] = {"step": t["steps"], "tilt": tilt, "shift": shift, "approach": self._approach()}


def outcome(t: dict, held: bool) -> str:
    r, c = t["reflex"], t["closed"]
    if r is None:
        return "no reflex"
    if held:
        return "held"
    if r["tilt"] >= KNOCKED or r["shift"] >= KNOCKED:
        return "knocked before the beam broke"
    if c is not None and c["tilt"] >= TOPPLED:
        return "toppled while the fingers closed"
    return "upright when closed, lost later"


def first_touch(t: dict) -> str:
    """Where the hand stood to the block when something of the robot first touched it (a trial
    whose reflex did not fire)."""
    f = t["first"]
    if f is None:
        return "never touched"
    a = f["approach"]
    if f["what"] == "arm" or a is None:
        return "the arm touched it first"
    if a["below_top_mm"] < -9.0:
        return "the fingertips came down on its top"
    if abs(a["across_mm"]) > a["half_width_mm"]:
        return "the beam's line passed beside it"
    if abs(a["along_mm"]) > a["clearance_mm"]:
        return "it was off-centre between the fingers: a finger struck it"
    return "between the fingers, the beam not yet broken"


def touch_kind(c: dict | None) -> str:
    if c is None or not c["touches"]:
        return "nothing touches it"
    kinds = {(k, f) for k, f, _ in c["touches"]}
    if ("hand", "top") in kinds:
        return "the hand's body on its top face"
    if ("finger", "top") in kinds:
        return "a finger on its top face"
    fingers = sum(1 for k, f, _ in c["touches"] if k == "finger" and f == "side")
    if fingers >= 2:
        return "both fingers on its sides"
    return "one finger on a side" if fingers else "the hand or arm on a side"


def image_split(records: list[dict], aimed_image) -> tuple[np.ndarray, np.ndarray] | None:
    """Each aimed trial's miss in the image, split at the target's perceived centre c^t (the
    record's): what the agent saw (c^t against the block's true centre, projected) and what its
    motion did (the aimed pose's beam centre, projected, against c^t).  Arrays (n, 3): u, v, d."""
    by_place = {}
    for xy, block, beam in aimed_image:
        by_place[json.dumps(xy)] = (block, beam)
    seen, moved = [], []
    for r in records:
        hit = by_place.get(json.dumps(r["placement"]))
        centre = (r.get("target") or {}).get("centre")
        if hit is None or centre is None or (r.get("plan") or {}).get("q_corrected") is None:
            continue
        block, beam = hit
        seen.append(np.asarray(centre, float) - block)
        moved.append(beam - np.asarray(centre, float))
    return (np.array(seen), np.array(moved)) if seen else None


def _uvd(x: np.ndarray) -> str:
    return ", ".join(f"{np.median(np.abs(x[:, k])):.1f} ({np.median(x[:, k]):+.1f})" for k in range(3))


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("stage")
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--grip-force", type=float)
    ap.add_argument("--pad-friction", type=float)
    ap.add_argument("--aim", choices=AIMS)
    ap.add_argument("--cosine", type=float, metavar="C",
                    help="the learned approach rule's C(g_f, o) replaced by C, in [-1, 1]")
    ap.add_argument("fields", nargs="*", metavar="FIELD=VALUE")
    args = ap.parse_intermixed_args(argv)  # FIELD=VALUE before or after the options
    if args.cosine is not None and not -1.0 <= args.cosine <= 1.0:
        raise SystemExit(f"--cosine = {args.cosine:g}; allowed: a cosine in [-1, 1]")
    body, stage_params = {}, {}
    for text in args.fields:
        key, _, value = text.partition("=")
        if key == "stop_on_reflex":
            if value not in ("true", "false"):
                raise SystemExit(f"stop_on_reflex = {value!r}; allowed: true, false")
            stage_params[key] = value == "true"
        else:
            body[key] = field_value(value)
    tracer = Tracer(args.grip_force, args.pad_friction, args.aim, args.cosine)
    lines, same = rerun_stage(args.run_dir, args.stage, args.trials, tracer.prepare, body, stage_params)
    records = [json.loads(line) for line in lines]
    # each record's trial: the last placement of its blocks before the next record's
    traces, k = [], len(tracer.trials)
    for r in reversed(records):
        k = next(j for j in range(k - 1, -1, -1) if tracer.trials[j]["xy"] == r["placement"])
        traces.append(tracer.trials[k])
    traces.reverse()
    changed = list(args.fields)
    if args.grip_force is not None:
        changed.append(f"grip force {args.grip_force:g} N")
    if args.pad_friction is not None:
        changed.append(f"pad friction {args.pad_friction:g}")
    if args.aim is not None:
        changed.append(f"the aim exact ({args.aim})")
    if args.cosine is not None:
        changed.append(f"the approach rule's C(g_f, o) = {args.cosine:g}")
    held_of = [bool((r.get("truth") or {}).get("grasp")) for r in records]
    print(f"[{args.stage}] {len(records)} trials of {args.run_dir} re-run, "
          f"{'changed: ' + ', '.join(changed) if changed else 'as recorded'}; {same}")
    print(f"grasps (ground truth): {sum(held_of)} of {len(records)}")
    kinds = collections.Counter(outcome(t, h) for t, h in zip(traces, held_of))
    reflexes = [(t, h) for t, h in zip(traces, held_of) if t["reflex"] is not None]
    at_reflex = [t["reflex"]["approach"] for t, _ in reflexes if t["reflex"]["approach"]]
    print(f"the reflex fired in {len(reflexes)}; when it fired, medians: the beam "
          f"{np.median([a['below_top_mm'] for a in at_reflex] or [np.nan]):.1f} mm below the block's top, the hand's "
          f"axis {np.median([a['axis_tilt_deg'] for a in at_reflex] or [np.nan]):.0f} deg from straight down, the "
          f"beam's centre {np.median([abs(a['along_mm']) for a in at_reflex] or [np.nan]):.1f} mm from the block's "
          "centre along the line between the pads")
    if tracer.aimed:
        aimed = np.abs(np.array(tracer.aimed))
        print(f"the aimed final pose's beam centre from the block's centre, median along the camera's right, up and "
              f"viewing axes: {np.median(aimed[:, 0]):.1f}, {np.median(aimed[:, 1]):.1f}, "
              f"{np.median(aimed[:, 2]):.1f} mm ({len(aimed)} trials); signed (towards the right, up, away "
              f"from the camera): " + ", ".join(f"{v:.1f}" for v in np.median(np.array(tracer.aimed), axis=0)) + " mm")
    split = image_split(records, tracer.aimed_image)
    if split is not None:
        seen, moved = split
        print("the aim's miss in the image (u, v, d px), median |.| (signed): perception, the target's perceived "
              "centre against the block's true centre: " + _uvd(seen) + "; motion, the aimed beam centre against "
              "the perceived centre: " + _uvd(moved))
    firsts = [t["first"]["approach"] for t in traces if t["first"] and t["first"]["approach"]]
    if firsts:
        print("where the beam's centre stood to the block at the first touch (median): "
              f"{np.median([abs(a['across_mm']) for a in firsts]):.1f} mm across the finger line, "
              f"{np.median([abs(a['along_mm']) for a in firsts]):.1f} mm along it, "
              f"{np.median([a['below_top_mm'] for a in firsts]):.1f} mm below the top")
        angles = [t["first"]["motion_to_line_deg"] for t in traces if t["first"] and t["first"]["motion_to_line_deg"] is not None]
        if angles:
            print(f"the hand's motion at the first touch, to the line between the pads: median {np.median(angles):.0f} deg; "
                  f"within 45 deg (a finger leads) in {sum(x < 45 for x in angles)} of {len(angles)}")
    print(f"{'outcome':36s}{'trials':>7s}   after the closing time: what touches the block (trials; median force, N)")
    for kind, n in kinds.most_common():
        if kind == "no reflex":
            first = collections.Counter(first_touch(t) for t, h in zip(traces, held_of) if outcome(t, h) == kind)
            print(f"{kind:36s}{n:7d}   first touch: " + "; ".join(f"{k} {v}" for k, v in first.most_common()))
            continue
        group = [t for t, h in zip(traces, held_of) if outcome(t, h) == kind]
        touched = collections.Counter(touch_kind(t["closed"]) for t in group)
        forces = collections.defaultdict(list)
        for t in group:
            forces[touch_kind(t["closed"])].append(max((f for _, _, f in (t["closed"] or {}).get("touches", [])), default=0.0))
        depth = [t["closed"]["pads_below_top_mm"] for t in group if t["closed"]]
        opening = [t["closed"]["aperture"] for t in group if t["closed"]]
        print(f"{kind:36s}{n:7d}   " + "; ".join(f"{k} {v} ({np.median(forces[k]):.0f})" for k, v in touched.most_common())
              + (f"; pads' centre {np.median(depth):.0f} mm below the top" if depth else "")
              + (f"; the fingers {np.median(opening):.2f} open" if opening else ""))


if __name__ == "__main__":
    main(sys.argv[1:])

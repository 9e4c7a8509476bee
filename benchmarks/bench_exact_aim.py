"""How much of a run's grasping its aim costs: the rest of a finished run's curriculum re-run with
the final pose's correction made exact (issue 39, item 4).

The agent corrects its final pose q*_f through the local Jacobian fitted from its graph, so that
its palm centre meets the target's perceived centre c^t.  Here that one step is solved instead on
the arm's true kinematics (experimenter's side, ground truth):

- ``--aim perceived`` puts the beam's centre where the agent meant its palm to go (c^t, node
  n_f's own offset between its palm centre and the beam's kept): the local Jacobian made exact
  for the aim;
- ``jacobian`` does that and also solves the pre-shape's translation (back along the gripper
  vector g_f that the agent sees, by its learned length) on the true kinematics, the roll held:
  the local Jacobian made exact wherever the agent uses it;
- ``true`` puts the beam's centre on the target block's true centre, perception made exact too;
- ``level`` does that and also turns the wrist's roll so that the line between the pads is as
  level as it can be at that pose, and the whole trajectory takes that roll (as the paper's
  wrist method applies the roll it copies);
- ``aligned`` does that and also puts the pre-shape on the hand's axis at the aimed pose, the
  beam as far back along it as the agent's own pre-shape put it; the final motion is still one
  joint-space segment;
- ``straight`` is ``aligned`` with the final motion made a straight line along that axis,
  through waypoints every 2 cm solved onto it (where the agent's one joint-space segment from
  q*_p to q*_f leaves the axis line: ``final_motion``).

Everything else is the agent's: the nodes it picks, its pre-shape's length, the rules it learns,
the offsets it searches.  So the difference from the run as recorded is what the aim costs.

With ``--max-axis-tilt DEG`` the trials also choose their final node only among the candidates
whose hand points within DEG of straight down (while one does; the nodes' poses on the arm's
true kinematics): how much the steepness of the hand's approach decides.

Usage: ``.venv/bin/python benchmarks/bench_exact_aim.py RUN [RUN ...] --from STAGE [--aim
perceived|jacobian|true|level|aligned|straight ...] --out DIR [--max-axis-tilt DEG]``; with no
``--aim``, the runs are tabulated and split as recorded, and nothing is copied.  For each aim,
each RUN is copied to ``DIR/AIM/<its name>`` (``DIR/AIM-axisDEG/...`` with a tilt; an
existing copy resumes), its records and checkpoints from STAGE on are removed, and those stages
run again with the exact correction.  Prints a table: pooled over the runs, each stage's Palmar bumps (the reflex fired:
the agent's count) and grasps (ground truth), as recorded and with each exact aim; then the same
trials by the tilt of the line between the pads from the horizontal at the aimed pose (ground
truth), which decides whether an upright block fits between them, by the hand's axis from
straight down, by the chosen node's C(g_f, o), and by how far the final motion strays from the
hand's axis (``final_motion``, with the medians of its direction and of the gripper vector's).
The stages' grasp rows beside the paper's (its 95% intervals) are drawn to
``DIR/rows-AIM[-AIM...].png``.  ``pps-seeds DIR/AIM`` tabulates the copies as it does any runs.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from unittest import mock

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_trial import copy_before, run_config  # noqa: E402

AIMS = ("perceived", "jacobian", "true", "level", "aligned", "straight")
#: the aims whose final pose and whole trajectory take the roll that levels the pads' line
LEVELLED = ("level", "aligned", "straight")
#: the straight approach's waypoints' spacing along the hand's axis (m)
STRAIGHT_STEP = 0.02
#: the placements of each of the paper's trial sets (its rates are of 40)
PAPER_TRIALS = 40


def seen_uvd(body, points: np.ndarray) -> np.ndarray:
    """Where world ``points`` (n x 3) are seen: u, v and disparity (n x 3), by ``body``'s camera."""
    from ppsframework.plugins.bodies import sapien_world as sw

    uv, depth = sw.project(np.asarray(points, float), body._cam_matrix, body._K)
    return np.column_stack([uv, body._disparity_gain / depth])


def _beam_uvd(body, limits: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Where the beam's centre is seen (u, v, disparity) with the arm at ``q`` (kinematics only)."""
    return seen_uvd(body, body._hand_point(body.check_pose(np.clip(q, limits[:, 0], limits[:, 1])))[None])[0]


def _true_centre(body, seen: np.ndarray) -> np.ndarray:
    """(u, v, disparity) of the true centre of the placed block seen nearest ``seen`` (c^t)."""
    uvd = seen_uvd(body, np.array([np.asarray(p, float) for p, _ in body._placed_pose.values()]))
    return uvd[int(np.argmin(np.linalg.norm(uvd[:, :2] - seen[:2], axis=1)))]


def _solve(body, limits: np.ndarray, q: np.ndarray, goal: np.ndarray, joints: list[int]) -> np.ndarray:
    """The smallest change of ``joints`` (damped Gauss-Newton, finite differences) that brings
    the beam's seen centre to ``goal``, within 0.02 px."""
    for _ in range(30):
        now = _beam_uvd(body, limits, q)
        miss = goal - now
        if np.linalg.norm(miss) < 0.02:
            break
        J = np.zeros((3, len(q)))
        for k in joints:
            dq = np.zeros(len(q))
            dq[k] = 1e-4
            J[:, k] = (_beam_uvd(body, limits, q + dq) - now) / 1e-4
        step = J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(3), miss)
        step *= min(1.0, 0.2 / max(1e-9, float(np.abs(step).max())))  # at most 0.2 rad a joint
        q = np.clip(q + step, limits[:, 0], limits[:, 1])
    return q


def exact_translation(body, limits: np.ndarray, q: np.ndarray, delta_c: np.ndarray) -> np.ndarray:
    """``q`` moved so that the beam's seen centre moves by ``delta_c`` (u, v, disparity), solved on
    the true kinematics with the wrist's roll held: what the agent's ``translated_q`` means to do
    through its local Jacobians."""
    _, others = _roll_and_others(body, len(q))
    goal = _beam_uvd(body, limits, q) + np.asarray(delta_c, float)
    return _solve(body, limits, np.asarray(q, float).copy(), goal, others)


def hand_frame(body, limits: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """With the arm at ``q`` (within ``limits``; kinematics only): the beam's centre, the hand's
    axis (unit, from the gripper's base to the beam's centre) and the unit line from one pad's
    face to the other's."""
    links = body.check_pose(np.clip(np.asarray(q, float), limits[:, 0], limits[:, 1]))
    a, b = body._pad_faces(links)
    beam = (a + b) / 2
    axis = beam - links[body.layout.gripper_base].entity_pose.p
    return beam, axis / np.linalg.norm(axis), (b - a) / np.linalg.norm(b - a)


def _roll_and_others(body, n: int) -> tuple[int, list[int]]:
    """The wrist's roll joint among ``n`` arm joints, and every other joint."""
    w = body.info.wrist_joint % n
    return w, [k for k in range(n) if k != w]


def finger_line_rise(body, limits: np.ndarray, q: np.ndarray) -> float:
    """|sin| of the angle between the line from one pad to the other and the horizontal at ``q``."""
    return abs(float(hand_frame(body, limits, q)[2][2]))


def _levelled(body, limits: np.ndarray, q: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """``q`` (its beam on ``goal``) with the wrist's roll that makes the pads' line most nearly
    level (of 145 rolls across its range, the nearest within 0.02 of the best), the other joints
    solved again to keep the beam on ``goal``; twice, as that moves the line a little."""
    w, others = _roll_and_others(body, len(q))
    rolls = np.linspace(limits[w, 0], limits[w, 1], 145)
    for _ in range(2):
        rise = np.array([finger_line_rise(body, limits, np.concatenate([q[:w], [r], q[w + 1:]])) for r in rolls])
        near = np.flatnonzero(rise <= rise.min() + 0.02)
        q[w] = rolls[near[np.argmin(np.abs(rolls[near] - q[w]))]]
        q = _solve(body, limits, q, goal, others)
    return q


def exact_correction(body, aim: str):
    """A replacement for ``corrected_pose(g, node, target_centre, limits)`` that solves the
    correction on ``body``'s kinematics: the smallest joint change that brings the beam's centre
    to the aim's goal (and with ``level``, the roll that levels the pads' line)."""
    if aim not in AIMS:
        raise ValueError(f"aim = {aim!r}; allowed: {', '.join(AIMS)}")

    def corrected_pose(g, node: int, target_centre, limits: np.ndarray) -> np.ndarray:
        limits = np.asarray(limits, float)
        q = g.q[node].astype(float)
        seen = np.asarray(target_centre, float)
        if aim in ("perceived", "jacobian"):  # the palm centre onto c^t, n_f's palm-to-beam offset kept
            goal = seen - (g.c_palm[node].astype(float) - _beam_uvd(body, limits, q))
        else:
            goal = _true_centre(body, seen)
        q = _solve(body, limits, q, goal, list(range(len(q))))
        return _levelled(body, limits, q, goal) if aim in LEVELLED else q

    return corrected_pose


def straight_approach(body, limits: np.ndarray, q_p: np.ndarray, q_f: np.ndarray) -> list[np.ndarray]:
    """Waypoints from a pre-shape to ``q_f`` along a straight line: the beam's centre on the
    hand's axis at ``q_f`` (the gripper's base to the beam), as far back from ``q_f``'s beam as
    ``q_p``'s beam lies, every ``STRAIGHT_STEP`` of the way, each pose solved from the one
    nearer ``q_f`` with the wrist's roll held; ends with ``q_f``."""
    limits = np.asarray(limits, float)
    q_f = np.asarray(q_f, float)
    _, others = _roll_and_others(body, len(q_f))
    beam, axis, _ = hand_frame(body, limits, q_f)
    back = float(np.linalg.norm(hand_frame(body, limits, q_p)[0] - beam))
    chain = [q_f]
    for s in list(np.arange(STRAIGHT_STEP, back, STRAIGHT_STEP)) + [back]:
        goal = seen_uvd(body, (beam - s * axis)[None])[0]
        chain.append(_solve(body, limits, chain[-1].copy(), goal, others))
    return chain[::-1]


def _segment_key(start, goal) -> bytes:
    return np.round(np.concatenate([start, goal]).astype(float), 9).tobytes()


def along_chains(body, chains: dict, own):
    """A replacement for ``body._drive`` (``own``) that drives a segment registered in ``chains``
    (``_segment_key`` of its ends -> its poses) through its poses: the body's interpolation piece
    by piece at the pace ``own`` keeps, without stopping between pieces, then ``own`` from the
    last but one pose, which settles at the goal; any other segment is ``own``'s."""

    def drive(start, goal, max_step, armed):
        chain = chains.get(_segment_key(start, goal))
        if chain is None:
            yield from own(start, goal, max_step, armed)
            return
        for a, c in zip(chain[:-2], chain[1:-1]):
            yield from body._interpolate(a, c, max_step, armed)
        yield from own(chain[-2], goal, max_step, armed)
    return drive


def axis_tilt(body, q: np.ndarray) -> float:
    """The hand's axis (the gripper's base to the beam's centre) from straight down (deg), the arm
    at ``q`` (kinematics only), as ``approach_truth`` measures it."""
    limits = np.asarray(body.info.limits, float)
    return float(np.degrees(np.arccos(np.clip(-hand_frame(body, limits, q)[1][2], -1.0, 1.0))))


def steep_candidates(body, max_tilt: float, own):
    """A replacement for ``SelectCandidates.update`` (``own``): the agent's candidates, then only
    those whose hand at the node points within ``max_tilt`` degrees of straight down, while one
    does (experimenter's side: the nodes' poses on the arm's true kinematics)."""
    from ppsframework.actions import behaviours

    tilts = {}

    def update(leaf):
        status = own(leaf)
        g = leaf.services.graph
        if len(tilts.get(id(g), ())) != g.n_nodes:  # the graph's nodes, once (again if it grew)
            tilts[id(g)] = np.array([axis_tilt(body, q) for q in g.q])
        if status == behaviours.Status.SUCCESS:
            cand = np.asarray(leaf.get("candidates"))
            steep = cand[tilts[id(g)][cand] <= max_tilt]
            if len(steep):
                leaf.set("candidates", steep)
        return status
    return update


def install(body, aim: str, max_tilt: float | None = None):
    """Every final-pose correction of the agent (``corrected_pose``) made exact for ``body``, and
    with ``level`` every waypoint given the final pose's roll (the return home the forward's) and
    the records' ground truth of the aimed pose taken at that roll; with ``max_tilt``, the
    candidate final nodes kept to those whose hand points within that of straight down
    (``steep_candidates``); with ``jacobian``, the pre-shape's translation too
    (``exact_translation`` for the graph's ``translated_q`` while the pre-shape is made); with
    ``aligned`` as ``level``, and the pre-shape on the hand's axis (``straight_approach``'s first
    pose); with ``straight`` as ``aligned``, and the final motion driven along that axis
    (``straight_approach``, ``along_chains``); returns the function
    that puts the agent's own back."""
    from ppsframework.actions import behaviours
    from ppsframework.plugins.stages import trials

    own = (behaviours.corrected_pose, behaviours.with_wrist, trials._approach_truth,
           behaviours.SelectCandidates.update, behaviours.Preshape.update)
    behaviours.corrected_pose = exact_correction(body, aim)
    if max_tilt is not None:
        behaviours.SelectCandidates.update = steep_candidates(body, max_tilt, own[3])
    if aim == "jacobian":
        def exact_preshape(leaf):
            limits = np.asarray(leaf.services.agent.info.limits, float)
            with mock.patch.object(leaf.services.graph, "translated_q",
                                   lambda q, delta_c, **_: exact_translation(body, limits, q, delta_c)):
                return own[4](leaf)
        behaviours.Preshape.update = exact_preshape
    if aim in ("aligned", "straight"):
        chains = {}

        def preshape(leaf):
            status = own[4](leaf)
            if status == behaviours.Status.SUCCESS:
                q_p, q_f = leaf.get("approach")
                chain = straight_approach(body, leaf.services.agent.info.limits, q_p, q_f)
                if aim == "straight":  # driven through the chain; aligned: one segment to q_f
                    chains[_segment_key(chain[0], chain[-1])] = chain
                    chains[_segment_key(chain[-1], chain[0])] = chain[::-1]
                leaf.set("approach", [chain[0], chain[-1]])
                leaf.set("plan", {**leaf.get("plan"), "q_preshape": chain[0].tolist()})
            return status
        behaviours.Preshape.update = preshape
        if aim == "straight":
            body._drive = along_chains(body, chains, body._drive)
    if aim in LEVELLED:
        w, _ = _roll_and_others(body, body.info.n_joints)
        roll = {}

        def with_wrist(leaf, waypoints):
            if "q_final" in type(leaf).reads:  # the forward motion: the levelled final pose's roll
                roll["w"] = float(np.asarray(leaf.get("q_final"), float)[w])
            out = [np.array(q, dtype=float) for q in waypoints]
            for q in out:
                q[w] = roll["w"]
            return out
        behaviours.with_wrist = with_wrist
        # the records' ground truth of the aimed pose: its own (levelled) roll, not a chosen one
        trials._approach_truth = lambda ctx, plan, block: own[2](ctx, {k: v for k, v in plan.items()
                                                                       if k != "wrist"}, block)

    def undo():
        (behaviours.corrected_pose, behaviours.with_wrist, trials._approach_truth,
         behaviours.SelectCandidates.update, behaviours.Preshape.update) = own
        body.__dict__.pop("_drive", None)
    return undo


def rerun_from(run_dir: Path, stage: str, aim: str, out: Path, max_tilt: float | None = None) -> Path:
    """``run_dir`` copied to ``out`` (an existing copy resumes) and its stages from ``stage`` on run
    again, in this process with one worker, with the exact correction (and with ``max_tilt``,
    the steep candidates only)."""
    from ppsframework.curriculum import run_curriculum
    from ppsframework.plugin_manager import build_plugin_manager
    from ppsframework.world import build_world

    cfg, names = run_config(run_dir, stage)
    cfg.parallel = {"workers": 1, "backend": "processes", "address": ""}
    if not out.exists():
        copy_before(run_dir, out, names, stage)
    summary = out / "summary.json"
    if summary.exists() and set(names) <= set(json.loads(summary.read_text())["stages"]):
        return out  # finished: nothing to run again
    plugins = build_plugin_manager()
    world = build_world(cfg, plugins)
    undo = install(world.body, aim, max_tilt)
    try:
        run_curriculum(cfg, out, plugins, lambda: world, show_progress=False,
                       log=lambda m: print(f"{out.name}: {m}", flush=True))
    finally:
        undo()
        world.body.close()
    return out


def stage_counts(run_dir: Path) -> dict[str, tuple[int, int, int]]:
    """Each trial stage's (trials, Palmar bumps, grasps held) from the run's summary."""
    stages = json.loads((run_dir / "summary.json").read_text())["stages"]
    return {name: (int(s["trials"]), int(s["palmar_bump"]) + int(s["grasp"]), int(s["true_grasp"]))
            for name, s in stages.items() if "true_grasp" in s and "palmar_bump" in s}


def _approach(field: str):
    """The aimed pose's ground truth ``field`` of a trial's record (``truth.approach``), or None."""
    return lambda rec: ((rec.get("truth") or {}).get("approach") or {}).get(field)


def _degrees(bands) -> list[str]:
    return [f"{lo:.0f}–{int(hi):.0f}°" for lo, hi in bands]


#: how far back from the aimed pose (m), along the hand's axis, the final motion's stray is taken
STRAY_SPAN = 0.06
STRAYS = ((0.0, 6.0), (6.0, 10.0), (10.0, 20.0), (20.0, 1e9))


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """The angle between ``a`` and ``b`` (deg), by the agent's own cosine."""
    from ppsframework.actions.behaviours import cosine

    return float(np.degrees(np.arccos(np.clip(cosine(a, b), -1.0, 1.0))))


def final_motion(body, graph, rec: dict, roll_from_plan: bool) -> dict | None:
    """The kinematics of a trial's final motion, the one joint-space segment from q*_p to q*_f
    (experimenter's side): ``stray_mm``, the most the beam's centre strays along the line between
    the pads from the hand's axis at q*_f while it is within ``STRAY_SPAN`` of q*_f along that
    axis (a finger meets the block's top when the stray passes the room between pad and block);
    ``exact_translation_stray_mm``, the same had the pre-shape's translation by its length along
    g_f (the agent's, through the local Jacobian) been solved on the true kinematics, still one
    segment; ``motion_deg``, the segment's direction against that axis; ``length_mm``, the beam's
    travel along it; ``g_deg``, the gripper vector g_f that the agent saw at n_f against the
    hand's true axis at n_f, both seen (u, v, d).
    The roll is the plan's chosen one with ``roll_from_plan`` (where it chose one), else q*_f's
    own for both ends (an exact aim's level roll).  None for a trial without a pre-shape."""
    plan = rec.get("plan") or {}
    if plan.get("q_preshape") is None or plan.get("q_corrected") is None or plan.get("final_node") is None:
        return None
    limits = np.asarray(body.info.limits, float)
    w, _ = _roll_and_others(body, len(limits))
    q_f, q_p = np.array(plan["q_corrected"], float), np.array(plan["q_preshape"], float)
    if roll_from_plan and plan.get("wrist") is not None:
        q_f[w] = q_p[w] = plan["wrist"]
    elif not roll_from_plan:  # every waypoint took the aimed pose's roll
        q_p[w] = q_f[w]
    beam, axis, line = hand_frame(body, limits, q_f)

    def stray(q_start):
        poses = (q_start + (q_f - q_start) * t for t in np.linspace(0.0, 1.0, 41))
        path = np.array([hand_frame(body, limits, q)[0] for q in poses]) - beam
        back = -(path @ axis)
        near = (back >= 0) & (back <= STRAY_SPAN)
        return (1000 * float(np.abs(path[near] @ line).max()) if near.any() else None), path[0]

    stray_mm, start = stray(q_p)
    g_f = graph.g[int(plan["final_node"])].astype(float)
    exact_mm = None
    if plan.get("preshape_length") is not None and np.linalg.norm(g_f) > 0:
        # the pre-shape's translation along g_f solved on the true kinematics, the roll held
        delta = -float(plan["preshape_length"]) * g_f / np.linalg.norm(g_f)
        exact_mm = stray(exact_translation(body, limits, q_f, delta))[0]
    node_beam, node_axis, _ = hand_frame(body, limits, graph.q[int(plan["final_node"])])
    seen = seen_uvd(body, np.stack([node_beam, node_beam - 0.05 * node_axis]))
    return {"stray_mm": stray_mm, "exact_translation_stray_mm": exact_mm,
            "motion_deg": _angle(-start, axis), "length_mm": 1000 * float(np.linalg.norm(start)),
            "g_deg": _angle(g_f, seen[0] - seen[1])}


FINGER_TILTS = ((0.0, 20.0), (20.0, 45.0), (45.0, 90.01))
AXIS_TILTS = ((0.0, 40.0), (40.0, 50.0), (50.0, 60.0), (60.0, 180.01))
#: the cosine rule's values of C(g_f, o), each the middle of its band
COSINES = (-1.0, -0.5, 0.0, 0.5, 1.0)

#: what the trials are split by: the table's heading, the value in a trial's record, its bands
#: and their labels
SPLITS = (("the finger line's tilt from the horizontal at the aimed pose", _approach("finger_tilt_deg"),
           FINGER_TILTS, _degrees(FINGER_TILTS)),
          ("the hand's axis from straight down at the aimed pose", _approach("axis_tilt_deg"),
           AXIS_TILTS, _degrees(AXIS_TILTS)),
          ("C(g_f, o) of the chosen node, nearest of the cosine rule's values",
           lambda rec: (rec.get("plan") or {}).get("cos_gf_o"),
           tuple((c - 0.25, c + 0.25) for c in COSINES), [f"{c:+.1f}" for c in COSINES]),
          ("the final motion's stray along the line between the pads from the hand's axis at the aimed "
           f"pose, over its last {1000 * STRAY_SPAN:.0f} mm along that axis (kinematics; a straight approach is "
           "driven along the axis and not split)",
           lambda rec: (rec.get("final_motion") or {}).get("stray_mm"),
           STRAYS, [f"{lo:.0f}–{hi:.0f} mm" if hi < 1e8 else f"over {lo:.0f} mm" for lo, hi in STRAYS]))


def aimed_trials(run_dirs: list[Path], stages: list[str]) -> list[dict]:
    """The records of the trials of ``stages`` whose records are one set of trials (a sweep's
    tries are left out) and record the aimed pose's ground truth (``truth.approach``), each with
    its run's directory as ``_run``."""
    out = []
    for run in run_dirs:
        summary = json.loads((run / "summary.json").read_text())["stages"]
        for stage in stages:
            path = run / "records" / f"{stage}.jsonl"
            lines = path.read_text().splitlines() if path.exists() else []
            if len(lines) == int(summary[stage]["trials"]):
                out += [{**rec, "_run": str(run)} for rec in map(json.loads, lines)
                        if (rec.get("truth") or {}).get("approach")]
    return out


def by_band(records: list[dict], value, bands) -> list[tuple[int, int, int, list]]:
    """(trials, reflex fired, held, the hand's axis from straight down of each) in each of
    ``bands`` of ``value(record)``, over the ``records`` (``aimed_trials``) that have a value."""
    out = [[0, 0, 0, []] for _ in bands]
    for rec in records:
        x = value(rec)
        if x is None:
            continue
        k = next(k for k, (lo, hi) in enumerate(bands) if lo <= x < hi)
        out[k][0] += 1
        out[k][1] += bool((rec.get("forward") or {}).get("reflex"))
        out[k][2] += bool(rec["truth"].get("grasp"))
        out[k][3].append(rec["truth"]["approach"]["axis_tilt_deg"])
    return [tuple(x) for x in out]


def add_final_motions(runs: dict, trials: dict, aims: dict) -> None:
    """Each trial's ``final_motion`` (as its record's ``final_motion``) on each side but a
    straight approach's, and a line of their medians for each side."""
    from ppsframework.graph import PPSGraph
    from ppsframework.world import build_world

    bodies = {}
    print("\nthe final motion, medians: its direction against the hand's axis at the aimed pose; the "
          "gripper vector g_f seen at n_f against the hand's true axis there, seen; the beam's travel; "
          "its stray (below), and the stray had the pre-shape's translation along g_f been exact "
          "(kinematics)")
    for side, dirs in runs.items():
        aim = aims.get(side)
        if aim == "straight":
            print(f"- {side}: driven along the hand's axis")
            continue
        out = []
        for run in dirs:
            cfg, _ = run_config(run, "babble")
            name = str(cfg.body.name)
            if name not in bodies:
                bodies[name] = build_world(cfg).body
            graph = PPSGraph.load(run / "graph.npz")
            for rec in trials[side]:
                if rec.get("_run") == str(run):
                    rec["final_motion"] = final_motion(bodies[name], graph, rec, aim not in LEVELLED)
                    out.append(rec["final_motion"])
        done = [m for m in out if m]
        def median(key):
            values = [m[key] for m in done if m[key] is not None]
            return np.median(values) if values else np.nan
        print(f"- {side}: {median('motion_deg'):.0f}°, {median('g_deg'):.0f}°, {median('length_mm'):.0f} mm; "
              f"{median('stray_mm'):.1f} mm, {median('exact_translation_stray_mm'):.1f} mm ({len(done)} trials)"
              if done else f"- {side}: –")
    for body in bodies.values():
        body.close()


def rows_figure(path: Path, run: Path, sides: dict, stages: list[str]) -> Path | None:
    """A bar chart of each stage's grasps held (ground truth, pooled) on each side, with the
    paper's rate and its 95% interval (Wilson, over the paper's ``PAPER_TRIALS``) where the run's
    curriculum gives the paper's grasps; written to ``path``.  None when no stage has them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ppsframework.learning import wilson_interval
    from ppsframework.report import add_paper_numbers

    cfg, _ = run_config(run, "babble")
    add_paper_numbers(cfg)
    paper = {s: (cfg.curriculum.stages[s].get("paper") or {}).get("grasp") for s in stages}
    shown = [s for s in stages if paper[s] is not None]
    if not shown:
        return None
    x = np.arange(len(shown))
    width = 0.8 / len(sides)
    fig, ax = plt.subplots(figsize=(9.5, 4), dpi=110)
    for k, (side, counts) in enumerate(sides.items()):
        rate = [100 * sum(c[s][2] for c in counts) / max(1, sum(c[s][0] for c in counts)) for s in shown]
        ax.bar(x - 0.4 + (k + 0.5) * width, rate, width, label=side)
    rates = [100 * paper[s] / PAPER_TRIALS for s in shown]
    lo, hi = zip(*(wilson_interval(int(paper[s]), PAPER_TRIALS) for s in shown))
    ax.errorbar(x, rates, yerr=[np.subtract(rates, 100 * np.array(lo)), np.subtract(100 * np.array(hi), rates)],
                fmt="k_", markersize=28, capsize=6, elinewidth=1.5,
                label=f"the paper (95% interval, of {PAPER_TRIALS})")
    ax.set_xticks(x, shown)
    ax.set_ylabel("grasps held, % (ground truth, pooled)")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # beside the bars, over none
    runs = len(next(iter(sides.values())))
    ax.set_title(f"{runs} runs as recorded" + (", and re-run with the aim made exact" if len(sides) > 1 else ""),
                 fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", type=Path, nargs="+")
    ap.add_argument("--from", dest="stage", required=True, help="the first stage to run again")
    ap.add_argument("--aim", nargs="*", default=[], choices=AIMS,
                    help="the exact aims to re-run with; none: the runs as recorded only, nothing copied")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--max-axis-tilt", type=float, metavar="DEG",
                    help="the candidate final nodes kept to those whose hand points within DEG of straight down "
                         "(while one does); the copies go to DIR/AIM-axisDEG")
    args = ap.parse_args(argv)
    tilt = args.max_axis_tilt
    if tilt is not None and not 0 < tilt <= 180:
        raise SystemExit(f"--max-axis-tilt = {tilt:g}; allowed: degrees in (0, 180]")
    kind = {aim: aim if tilt is None else f"{aim}-axis{tilt:g}" for aim in args.aim}
    label = {aim: f"exact ({aim})" if tilt is None else f"exact ({aim}), axis within {tilt:g}°" for aim in args.aim}
    names = [r.name for r in args.runs]
    if len(set(names)) != len(names):
        raise SystemExit(f"runs must have distinct names (their copies go to {args.out}/AIM/<name>): {names}")
    for run in args.runs:  # every run checked before any is copied
        run_config(run, args.stage)
    copies = {aim: [rerun_from(r.resolve(), args.stage, aim, args.out / kind[aim] / r.name, tilt)
                    for r in args.runs] for aim in args.aim}
    sides = {"as recorded": [stage_counts(r) for r in args.runs]}
    sides.update({label[aim]: [stage_counts(c) for c in cs] for aim, cs in copies.items()})
    first = copies[args.aim[0]][0] if args.aim else args.runs[0]
    order = list(json.loads((first / "summary.json").read_text())["stages"])
    stages = [s for s in order[order.index(args.stage):] if all(s in x for side in sides.values() for x in side)]
    made = []  # each copy's run.json, and the commit its re-run began at (its first new edit)
    if not args.aim:  # the runs themselves: the commit each was last written at
        made = [(json.loads((run / "run.json").read_text()), []) for run in args.runs]
    for cs in copies.values():
        for run, copy in zip(args.runs, cs):
            before = len(json.loads((run / "run.json").read_text()).get("edits", []))
            m = json.loads((copy / "run.json").read_text())
            made.append((m, (m.get("edits") or [])[before:before + 1]))
    commits = sorted({new[0]["commit"] if new else m.get("commit", "?") for m, new in made})
    renderers = sorted({m.get("renderer", "?") for m, _ in made})
    print(f"\n{len(args.runs)} runs ({', '.join(names)}), from {args.stage} on, "
          f"{'re-run' if args.aim else 'as recorded'} at commit "
          f"{', '.join(commits)}, renderer {', '.join(renderers)}; pooled, each stage's Palmar bumps "
          "(the reflex fired: the agent's count) / grasps held (ground truth)\n")
    print("| stage | trials | " + " | ".join(sides) + " |")
    print("|---|---|" + "---|" * len(sides))
    for s in stages:
        n = sum(x[s][0] for x in sides["as recorded"])
        cells = [f"{sum(x[s][1] for x in side)} / {sum(x[s][2] for x in side)}" for side in sides.values()]
        print(f"| {s} | {n} | " + " | ".join(cells) + " |")
    figure = rows_figure(args.out / f"rows-{'-'.join(kind[aim] for aim in args.aim) or 'recorded'}.png",
                         args.runs[0], sides, stages)
    if figure is not None:
        print(f"\nthe grasp rows beside the paper's: {figure}")
    runs = {"as recorded": list(args.runs), **{label[aim]: cs for aim, cs in copies.items()}}
    trials = {side: aimed_trials(dirs, stages) for side, dirs in runs.items()}  # read once, split four times
    add_final_motions(runs, trials, {label[aim]: aim for aim in args.aim})
    for what, value, bands, labels in SPLITS:
        split = {side: by_band(records, value, bands) for side, records in trials.items()}
        print(f"\nthe same trials by {what} (ground truth; a sweep's tries left out): trials, the "
              "reflex fired, held; and the hand's axis from straight down, median as recorded\n")
        print("| | " + " | ".join(split) + " | the hand's axis |")
        print("|---|" + "---|" * (len(split) + 1))
        for k, name in enumerate(labels):
            cells = [f"{n}: {r} ({100 * r / max(n, 1):.0f}%), {h} ({100 * h / max(n, 1):.0f}%)"
                     for n, r, h, _ in (b[k] for b in split.values())]
            axes = split["as recorded"][k][3]
            print(f"| {name} | " + " | ".join(cells) + f" | {f'{np.median(axes):.0f}°' if axes else '–'} |")


if __name__ == "__main__":
    main(sys.argv[1:])

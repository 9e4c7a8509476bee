"""Leaf behaviours of the Explore, Reach and Grasp skills.

Each leaf does one thing.  A leaf that decides (a target, a node, a path) completes in the tick
that starts it; a leaf that moves the arm (:class:`MotionLeaf`) takes time: it returns RUNNING
and advances its motion one event (a waypoint reached, the Palmar reflex firing) per tick, so a
guard above it, a monitor beside it in a parallel, or any composite can preempt it between
events (the arm then stops where it is).  The reflex's effect on the arm is such a guard
(:class:`StopArmOnReflex`), not code inside the moving leaf.

Leaves read and write the blackboard under ``/trial/``; the shared services (agent, graph,
perception, features, learned choices) arrive in ``setup(services=...)``.  No leaf sees ground
truth.
"""
import difflib
import inspect
import sys
import typing
from dataclasses import dataclass
from typing import Any

import numpy as np
import py_trees
from py_trees.common import Access, Status

from ppsframework.actions.services import Services
from ppsframework.body import Motion, MotionEvent, speed_kwargs
from ppsframework.features import GROUP_NAMES, Situation
from ppsframework.representation import iou
from ppsframework.senses import MoveResult

NS = "/trial/"

#: What each key of the trial's blackboard (``/trial/KEY``) holds.  A leaf declares the keys it
#: reads and writes (``Leaf.reads``, ``Leaf.writes``); ``pps-plugins LEAF`` lists them with these.
BLACKBOARD = {
    "home_senses": "the percept at home before the motion (Senses)",
    "objects": "every foreground object seen at home, by label (ObjectRep)",
    "target": "the object to reach (ObjectRep; OffsetTarget may shift its centre)",
    "situation": "the target as the graph's features see it (Situation)",
    "candidates": "the candidate final nodes (node indices)",
    "candidate_group": "the intersection group the candidates came from, and whether it is a fallback",
    "obstacles": "the other objects' masks and depth ranges the path keeps off",
    "final_node": "n_f, the chosen final node",
    "q_final": "q*_f, the final pose (corrected, pushed, pre-shaped, ...)",
    "approach": "the pre-shape's approach: the node before the final one and its pose",
    "path_goal": "the node the path is planned to (the pre-shape's, else n_f)",
    "path": "the planned path home -> n_f (node indices)",
    "wrist": "the wrist roll chosen for the whole trajectory",
    "plan": "what the leaves chose, for the record (a dict each adds to)",
    "motion": "the running motion, where a guard or monitor finds it (Motion)",
    "forward": "what the forward motion did: reached_final, change_at, reflex, passes, stopped_by, ...",
    "forward_frames": "the RGB percepts of the forward motion (grasp trials)",
    "returned": "what the return did, with the percepts P'' at each node when watched",
    "outcome": "each object's IOU at home after the motion, and the learned detector's bumps",
    "grasp_check": "the grasp check: did the target move with the hand all the way home (held)",
    "choice_notes": "what the candidate filters did, for the chooser's plan (short_g_dropped)",
    "result": "the agent's verdict: bump_any, bump_final, iou, palmar_bump, grasp, outcome",
}


def did_you_mean(name: str, known) -> str:
    """``"; did you mean 'x'?"`` for the known name nearest ``name``, or "" (for error messages)."""
    close = difflib.get_close_matches(name, list(known), n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


_CPP_TYPES = {str: "std::string", bool: "bool", int: "int", float: "double"}


class PortError(ValueError):
    """A leaf parameter (an input port) of the wrong name, type or value: names the leaf, the
    port and what is allowed."""


@dataclass(frozen=True)
class Port:
    """One parameter of a leaf: a typed input port of its BehaviorTree.CPP node, given in a tree
    file as the element's attribute of that name (``<ChooseFinalNode mode="feature"/>``) and in
    Python as the constructor's keyword argument.  ``choices``: the values allowed (none: any of
    the type); ``minimum``: the smallest; ``optional``: the port may be left out (None)."""

    type: type
    default: Any
    doc: str = ""
    choices: tuple = ()
    minimum: float | None = None
    optional: bool = False

    @property
    def cpp_type(self) -> str:
        """The port's type as BehaviorTree.CPP (and Groot2) name it."""
        return _CPP_TYPES.get(self.type, self.type.__name__)

    def allowed(self) -> str:
        if self.choices:
            text = ", ".join(map(str, self.choices))
        elif self.type is bool:
            text = "true, false"
        elif self.minimum is not None:
            text = f">= {self.minimum:g}" + (" (an integer)" if self.type is int else "")
        else:
            text = "an integer" if self.type is int else "a number" if self.type is float else "text"
        return text + (" (or left out)" if self.optional else "")

    def check(self, where: str, value: Any) -> Any:
        """``value`` as this port holds it, or a :class:`PortError` naming ``where``."""
        if value is None and (self.optional or self.default is None):
            return None
        ok = isinstance(value, bool) if self.type is bool else \
            isinstance(value, (int, float)) and not isinstance(value, bool) if self.type is float else \
            isinstance(value, int) and not isinstance(value, bool) if self.type is int else isinstance(value, self.type)
        if ok:
            value = self.type(value)
            if (self.choices and value not in self.choices) or \
                    (self.minimum is not None and not value >= self.minimum):
                ok = False
        if not ok:
            raise PortError(f"{where} = {value!r}; allowed: {self.allowed()}")
        return value

    def parse(self, where: str, text: str) -> Any:
        """An XML attribute's text as this port's value (BT.CPP's spelling: ``true``/``false``)."""
        try:
            if self.type is bool:
                if text.lower() not in ("true", "false"):
                    raise ValueError
                value = text.lower() == "true"
            else:
                value = self.type(text)
        except ValueError:
            raise PortError(f"{where} = {text!r}; allowed: {self.allowed()}") from None
        return self.check(where, value)


class Leaf(py_trees.behaviour.Behaviour):
    """A behaviour with typed parameters and blackboard keys declared up front.

    Parameters are input ports (:class:`Port`, in ``ports``): the constructor's keyword
    arguments, checked on construction, and the element's attributes in a tree file.  A leaf that
    writes its own ``__init__`` with named, annotated parameters gets its ports from that
    signature instead.  The leaves talk through the trial's blackboard (``/trial/``), each key it
    reads and writes declared in ``reads`` and ``writes`` and registered with py_trees' own
    blackboard client (READ / WRITE access), so that a leaf touching a key it did not declare
    fails; ``BLACKBOARD`` says what each key holds.  ``kind`` is the node's BT.CPP kind (Action,
    or Condition for a leaf that only checks and never runs for long).  A leaf class reaches tree
    files by being registered (``pps_register_leaves``).
    """

    ports: dict[str, Port] = {}
    kind: str = "Action"
    reads: tuple[str, ...] = ()
    writes: tuple[str, ...] = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        init = cls.__dict__.get("__init__")
        if init is not None:  # ports read from a signature: resolve postponed (string) annotations
            try:
                init.__annotations__ = typing.get_type_hints(init)
            except (NameError, TypeError):
                pass

    def __init__(self, name: str | None = None, *args, **params):
        super().__init__(name=name or type(self).__name__)
        specs = type(self).ports_of() if params or args or type(self).ports else {}
        if len(args) > len(specs):
            raise PortError(f"{type(self).__name__} takes {len(specs)} parameter(s) besides its name "
                            f"({', '.join(specs) or 'none'}), {len(args)} given")
        params.update(zip(specs, args))  # positional: in the order the ports are declared
        unknown = sorted(set(params) - set(specs))
        if unknown:
            raise PortError(f"{type(self).__name__}: unknown parameter(s) {', '.join(unknown)}"
                            f"{did_you_mean(unknown[0], specs)}; allowed: {', '.join(sorted(specs)) or 'none'}")
        for key, spec in specs.items():
            setattr(self, key, spec.check(f"{type(self).__name__}.{key}", params.get(key, spec.default)))
        self.bb = self.attach_blackboard_client(name=self.name)
        for k in self.reads:
            self.bb.register_key(key=NS + k, access=Access.READ)
        for k in self.writes:
            self.bb.register_key(key=NS + k, access=Access.WRITE)
        self.services: Services | None = None

    @classmethod
    def ports_of(cls) -> dict[str, Port]:
        """The leaf's input ports by name: ``ports`` (with its bases'), or, for a leaf whose own
        ``__init__`` names its parameters, those parameters (type from the annotation).  Worked out
        once per class (every leaf made, from a file or in Python, asks)."""
        if "_ports_of" not in cls.__dict__:
            cls._ports_of = cls._declared_ports()
        return dict(cls._ports_of)

    @classmethod
    def _declared_ports(cls) -> dict[str, Port]:
        named = {k: v for k, v in inspect.signature(cls.__init__).parameters.items()
                 if k not in ("self", "name") and v.kind in (v.POSITIONAL_OR_KEYWORD, v.KEYWORD_ONLY)}
        if not named:
            out: dict[str, Port] = {}
            for klass in reversed(cls.__mro__):
                out.update(klass.__dict__.get("ports", {}))
            return out
        hints = getattr(cls.__init__, "__annotations__", {})
        out = {}
        for k, v in named.items():
            hint = hints.get(k, type(v.default) if v.default is not v.empty else str)
            args = [a for a in typing.get_args(hint) if a is not type(None)]
            optional = len(args) < len(typing.get_args(hint)) or v.default is None
            kind = args[0] if args else hint
            out[k] = Port(kind if kind in _CPP_TYPES else str, None if v.default is v.empty else v.default,
                          optional=optional)
        return out

    def setup(self, **kwargs) -> None:
        services = kwargs.get("services")
        if not isinstance(services, Services):
            raise KeyError(f"{self.name}: setup needs services=Services(...), got {type(services).__name__}")
        self.services = services

    @classmethod
    def describe(cls) -> list[str]:
        """``pps-plugins LEAF``: the node's kind, its ports and its blackboard keys."""
        lines = [f"  {cls.kind} node (BehaviorTree.CPP); in a tree file: <{cls.__name__} name=\"...\""
                 + "".join(f' {k}="..."' for k in cls.ports_of()) + "/>"]
        ports = cls.ports_of()
        lines.append("  ports (the element's attributes):" if ports else "  ports: none")
        for k, port in ports.items():
            default = "(left out)" if port.default is None else repr(port.default)
            lines.append(f"    {k}: {port.type.__name__} = {default}   [allowed: {port.allowed()}]")
            if port.doc:
                lines.append(f"        {port.doc}")
        for what, keys in (("reads", cls.reads), ("writes", cls.writes)):
            lines.append(f"  blackboard {what}:" + ("" if keys else " none"))
            lines += [f"    /trial/{k}: {BLACKBOARD.get(k, '(not described)')}" for k in keys]
        return lines

    def attributes(self) -> dict:
        """The leaf's parameters as it holds them, by port name (an XML element's attributes)."""
        return {k: getattr(self, k) for k in type(self).ports_of()}

    def get(self, key):
        return self.bb.get(NS + key)

    def set(self, key, value) -> None:
        self.bb.set(NS + key, value)

    def has(self, key) -> bool:
        return self.bb.exists(NS + key)


class Succeed(Leaf):
    """Always SUCCESS (the branch a selector takes when nothing else is to be done)."""

    def update(self) -> Status:
        return Status.SUCCESS


class ObserveScene(Leaf):
    """At home: take a percept and find every foreground object's initial representation."""

    writes = ("home_senses", "objects")

    def update(self) -> Status:
        s = self.services.agent.senses()
        objs = self.services.perception.objects(s)
        self.set("home_senses", s)
        self.set("objects", {o.label: o for o in objs})
        self.feedback_message = f"{len(objs)} objects"
        return Status.SUCCESS


class SelectTarget(Leaf):
    """The target is the object of the given label (the largest object when no label given)."""

    reads = ("objects",)
    writes = ("target", "situation")

    ports = {"label": Port(str, None, "the label of the object to reach (left out: the largest "
                           "object in view)", optional=True)}

    def update(self) -> Status:
        objs = self.get("objects")
        if not objs:
            self.feedback_message = "no object in view"
            return Status.FAILURE
        label = self.label if self.label in objs else max(objs, key=lambda k: objs[k].mask.sum())
        target = objs[label]
        self.set("target", target)
        self.set("situation", Situation.from_object(self.services.graph, target))
        self.feedback_message = label
        return Status.SUCCESS


class SelectCandidates(Leaf):
    """Candidate final nodes by the learned intersection criterion, relaxing to the fallback
    groups (in learned order) while no node qualifies."""

    reads = ("situation",)
    writes = ("candidates", "candidate_group")

    def update(self) -> Status:
        learned = self.services.learned.intersection
        if not learned:
            self.feedback_message = "no intersection criterion learned yet"
            return Status.FAILURE
        feature = self.services.features[learned.feature]
        groups = feature(self.services.graph, self.get("situation"))
        for level, group in enumerate(learned.order):
            idx = np.nonzero(groups == group)[0] if group is not None else \
                np.arange(self.services.graph.n_nodes)
            if len(idx):
                self.set("candidates", idx)
                self.set("candidate_group", {"level": level, "group": group,
                                             "name": GROUP_NAMES.get(group, "any node"),
                                             "count": int(len(idx))})
                self.feedback_message = f"{len(idx)} candidates ({GROUP_NAMES.get(group, 'any')})"
                return Status.SUCCESS
        idx = np.arange(self.services.graph.n_nodes)
        self.set("candidates", idx)
        self.set("candidate_group", {"level": len(learned.order), "group": None,
                                     "name": "any node", "count": int(len(idx))})
        return Status.SUCCESS


def swept_groups(g, obj) -> np.ndarray:
    """Per edge of ``g``: the intersection group (``GROUP_NAMES``) of its swept mask and depth
    range with object ``obj``'s: 2 for the mask met, plus 1 for the depth range."""
    mask = g.swept_intersects(obj.mask, obj.d_range, need_depth=False)
    depth = g.swept_intersects(obj.mask, obj.d_range, need_mask=False)
    return 2 * mask.astype(np.int8) + depth.astype(np.int8)


def hand_groups(g, obj) -> np.ndarray:
    """Per node of ``g``: the intersection group of its stored hand mask and depth range with
    ``obj``'s (0 where the hand was not seen)."""
    mask = g.candidates(obj.mask, obj.d_range, which="hand", need_depth=False)
    depth = g.candidates(obj.mask, obj.d_range, which="hand", need_mask=False)
    return 2 * mask.astype(np.int8) + depth.astype(np.int8)


def obstacle_rule(leaf: Leaf):
    """The learned rule of what keeps off an obstacle, or the default (mask and depth)."""
    from ppsframework.choices import DEFAULT_OBSTACLE_RULE

    return leaf.services.learned.obstacles or DEFAULT_OBSTACLE_RULE


def met_by_level(groups: list[np.ndarray], exclude: tuple, size: int) -> list[np.ndarray]:
    """For each step of giving up a rule's groups (all of ``exclude``, then all but its first,
    ...): per element (node or edge), whether it meets an obstacle in a group still excluded;
    ``groups`` holds each obstacle's per-element groups."""
    out = []
    for k in range(len(exclude)):
        met = np.zeros(size, bool)
        for grp in groups:
            met |= np.isin(grp, exclude[k:])
        out.append(met)
    return out


class AvoidObstacles(Leaf):
    """Drop the candidate final nodes whose stored hand meets an obstacle (any object seen at
    home but the target; beyond the paper) in a group the learned rule excludes (with nothing
    learned: mask and depth); when every candidate would go, the rule's groups are given up in
    its order, and at the last every candidate is kept.  Writes the obstacles for PlanPath."""

    reads = ("candidates", "objects", "target")
    writes = ("candidates", "obstacles")

    def update(self) -> Status:
        g = self.services.graph
        target = self.get("target")
        obstacles = [o for k, o in self.get("objects").items() if k != target.label]
        cand = np.asarray(self.get("candidates"))
        levels = met_by_level([hand_groups(g, o)[cand] for o in obstacles], obstacle_rule(self).exclude,
                              len(cand))
        self.set("obstacles", obstacles)
        for met in levels:
            if not met.all():
                self.set("candidates", cand[~met])
                break
        count = int(levels[0].sum()) if levels else 0
        self.feedback_message = f"{len(obstacles)} obstacles, {count} candidates meet them"
        return Status.SUCCESS


class ChooseFinalNode(Leaf):
    """n_f: ``random`` over the whole graph, ``random_candidate`` among the candidates, or
    ``feature``: the candidate with the smallest value of the learned centre feature (in a
    fallback group, the candidate nearest the target centre in (u, v, d))."""

    reads = ("candidates", "candidate_group", "situation")
    writes = ("final_node", "q_final", "plan")

    ports = {"mode": Port(str, "random", "random: any node of the graph; random_candidate: any "
                          "candidate; feature: the candidate the learned centre feature ranks first",
                          choices=("random", "random_candidate", "feature"))}

    def update(self) -> Status:
        g, rng = self.services.graph, self.services.rng
        plan = {"selection": self.mode}
        if self.mode == "random":
            nf = int(rng.integers(g.n_nodes))
        else:
            cand = self.get("candidates")
            if self.mode == "random_candidate":
                nf = int(cand[rng.integers(len(cand))])
            elif self.has("candidate_group") and self.get("candidate_group")["level"] > 0 \
                    and self.has("situation"):
                # a fallback group: the learned feature was learned on candidates that met the
                # target in mask and depth; here they miss it in one of them, so the nearest in
                # (u, v, d), ||c^t - c^p||, leaves the correction the least to do
                d = g.centre_distances(self.get("situation").target_centre)[cand]
                nf = int(cand[int(np.argmin(d))])
                plan["selection_feature"] = "||c^t - c^p|| (fallback group)"
            else:
                name = self.services.learned.selection.feature
                values = self.services.features[name](g, self.get("situation"))[cand]
                nf = int(cand[int(np.argmin(values))])
                plan["selection_feature"] = name
        if self.has("situation"):
            s = self.get("situation")
            plan["centre_features"] = {name: float(f(g, s)[nf]) for name, f in
                                       self.services.features.items() if f.kind == "centre"}
            plan["intersection_groups"] = {name: int(f(g, s)[nf]) for name, f in
                                           self.services.features.items() if f.kind == "intersection"}
        plan["final_node"] = nf
        self.set("final_node", nf)
        self.set("q_final", g.q[nf].copy())
        self.set("plan", plan)
        self.feedback_message = f"n_f = {nf}"
        return Status.SUCCESS


class CorrectWithJacobian(Leaf):
    """q*_f: q_f moved so the palm centre meets the target centre, kept inside the joint ranges.

    The paper takes one step, q*_f = q_f + (c^t - c^p_f) Ĵ⁺(n_f).  Here the correction is cut
    into short steps (:func:`corrected_pose`), so that a long correction, as needed when no
    node's palm met the target, follows the hand's real path."""

    reads = ("final_node", "target", "plan")
    writes = ("q_final", "plan")

    def update(self) -> Status:
        g = self.services.graph
        nf = self.get("final_node")
        q = corrected_pose(g, nf, self.get("target").centre, self.services.agent.info.limits)
        plan = dict(self.get("plan"))
        plan["q_corrected"] = q.tolist()
        plan["correction_norm"] = float(np.linalg.norm(q - g.q[nf]))
        self.set("q_final", q)
        self.set("plan", plan)
        return Status.SUCCESS


def corrected_pose(g, node: int, target_centre, limits: np.ndarray) -> np.ndarray:
    """q*_f: node ``node``'s pose moved so its palm centre meets ``target_centre`` (u, v, d), in
    short steps through the damped pseudo-inverse of the local Jacobian
    (``PPSGraph.translated_q``, as the pre-shape is; the paper's single step is
    ``PPSGraph.corrected_q``), inside ``limits``."""
    delta = np.asarray(target_centre, float) - g.c_palm[node].astype(float)
    return g.translated_q(g.q[node], delta, limits=limits)


class PlanPath(Leaf):
    """Shortest path home -> n_f; with ``avoid_target`` the non-final edges whose swept mask or
    depth range meets the target are removed (relaxing to mask-and-depth, then to none)."""

    reads = ("final_node", "path_goal", "approach", "situation", "plan", "obstacles")
    writes = ("path", "plan")

    ports = {"avoid_target": Port(bool, False, "leave out the non-final edges whose swept hand meets "
                                  "the target"),
             "avoid_obstacles": Port(bool, False, "leave out the edges whose swept hand meets another "
                                     "object seen at home (beyond the paper)")}

    def _obstacle_levels(self, g) -> list:
        """(name, edges to leave out) for each step of giving up the learned rule's groups: every
        edge (the final ones too) whose swept mask and depth range meet an obstacle in a group
        the rule still excludes."""
        exclude = obstacle_rule(self).exclude
        obstacles = self.get("obstacles") if self.has("obstacles") else []
        levels = met_by_level([swept_groups(g, o) for o in obstacles], exclude, len(g.edges))
        return [("obstacles" if len(exclude) == 1 else
                 "obstacles (" + ", ".join(GROUP_NAMES[x] for x in exclude[k:]) + ")", bad)
                for k, bad in enumerate(levels)]

    def update(self) -> Status:
        g = self.services.graph
        nf = self.get("path_goal") if self.has("path_goal") else self.get("final_node")
        path, level = None, "none"
        levels = []  # (name, edges to leave out), tried in order until a path remains
        if self.avoid_target and self.has("situation"):
            s = self.get("situation")
            # the final edge may meet the target; with a pre-shape the final motion is off the
            # graph, so every edge of the path should keep clear of it
            final_edges = [] if self.has("approach") else \
                np.nonzero((g.edges[:, 0] == nf) | (g.edges[:, 1] == nf))[0]
            mask_hit = g.swept_intersects(s.target_mask, s.target_depth, need_depth=False)
            depth_hit = g.swept_intersects(s.target_mask, s.target_depth, need_mask=False)
            for name, bad in (("mask or depth", mask_hit | depth_hit), ("mask and depth", mask_hit & depth_hit)):
                bad = bad.copy()
                bad[final_edges] = False
                levels.append((name, bad))
        if self.avoid_obstacles:  # every level keeps off the obstacles too, then the obstacles alone
            obstacle_levels = self._obstacle_levels(g)
            target_levels = levels
            if obstacle_levels:  # (a learned rule may exclude nothing)
                levels = []
            for oname, blocked in obstacle_levels:
                levels += [(f"{oname}, target {name}", bad | blocked) for name, bad in target_levels]
                levels.append((oname, blocked))
            plan = dict(self.get("plan"))
            plan["obstacle_edges"] = int(obstacle_levels[0][1].sum()) if obstacle_levels else 0
            self.set("plan", plan)
        for level, bad in levels:
            path = g.shortest_path(nf, exclude_edges=np.nonzero(bad)[0])
            if path is not None:
                break
        if path is None:
            level = "none"
            path = g.shortest_path(nf)
        if path is None:
            self.feedback_message = f"no path to {nf}"
            return Status.FAILURE
        plan = dict(self.get("plan"))
        plan["path"] = path
        plan["edges_excluded"] = level
        self.set("path", path)
        self.set("plan", plan)
        return Status.SUCCESS


def with_wrist(leaf: Leaf, waypoints: list) -> list:
    """Replace the distal wrist roll (the body's ``wrist_joint``) of every waypoint by the trial's
    chosen value, when one was chosen (the paper's wrist orientation from past successes)."""
    if not leaf.has("wrist"):
        return waypoints
    w = leaf.services.agent.info.wrist_joint
    out = []
    for q in waypoints:
        q = np.array(q, dtype=float)
        q[w] = leaf.get("wrist")
        out.append(q)
    return out


def _changed(home_rgb: np.ndarray, rgb: np.ndarray, masks: list[np.ndarray], w) -> bool:
    diff = np.abs(rgb.astype(np.int16) - home_rgb.astype(np.int16)).max(axis=2) > w.pixel_threshold
    for m in masks:
        n = int(m.sum())
        if n and int((diff & m).sum()) >= max(w.min_pixels, w.min_fraction * n):
            return True
    return False


class PushThrough(Leaf):
    """q*_f moved on along the final motion (from the palm at the path's last node before it
    towards the target centre) by the learned ``push`` length, in target major-axis lengths
    (beyond the paper): the palm meets the target centre, as the paper aims, and the hand goes on
    through the block's visible surface instead of stopping on it.  No learned push, or 0: q*_f
    unchanged."""

    reads = ("path", "q_final", "target", "plan")
    writes = ("q_final", "plan")

    def update(self) -> Status:
        push = float(self.services.learned.push)
        path = self.get("path")
        if push == 0.0 or len(path) < 2:
            return Status.SUCCESS
        g = self.services.graph
        target = self.get("target")
        direction = np.asarray(target.centre, float) - g.c_palm[path[-2]].astype(float)
        norm = float(np.linalg.norm(direction))
        if norm == 0 or not np.isfinite(norm):
            return Status.SUCCESS
        length = push * float(np.linalg.norm(target.o))
        q = g.translated_q(self.get("q_final"), length * direction / norm,
                           limits=self.services.agent.info.limits)
        plan = dict(self.get("plan"))
        plan.update({"push_px": length, "q_pushed": q.tolist()})
        self.set("q_final", q)
        self.set("plan", plan)
        return Status.SUCCESS


class MotionLeaf(Leaf):
    """A leaf that moves the arm: it starts its motion on its first tick and advances it one
    event per tick, RUNNING until the motion ends (SUCCESS).  The running motion is on the
    blackboard as ``motion``, where a guard finds it; when a composite above preempts the leaf
    (a guard that fired, a monitor that succeeded in a parallel) the arm stops where it is and
    the leaf still writes what its motion did, with ``stopped_by`` the halt's reason
    (``preempted`` unless the guard gave one)."""

    def __init__(self, name: str | None = None, *args, **params):
        super().__init__(name, *args, **params)
        self.motion: Motion | None = None
        self._written = True

    def start(self) -> Motion:
        """Begin the motion (``self.services.agent.start_motion``)."""
        raise NotImplementedError

    def on_event(self, event: MotionEvent) -> None:
        """See each event of the running motion; may ``self.motion.halt(reason)``."""

    def write(self, result: MoveResult) -> None:
        """Put what the motion did on the blackboard."""
        raise NotImplementedError

    def initialise(self) -> None:
        self.motion, self._written = None, False

    def update(self) -> Status:
        if self.motion is None:
            self.motion = self.start()
            self.set("motion", self.motion)
        if not self.motion.done:
            event = self.motion.step()
            if not self.motion.done:
                self.on_event(event)
        if self.motion.done:
            self._write()
            return Status.SUCCESS
        self.feedback_message = f"at waypoint {self.motion.reached}"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self.motion is not None and not self._written:
            self.motion.halt("preempted")  # a guard that halted it first gave its own reason
            self._write()

    def _write(self) -> None:
        if not self._written:
            self._written = True
            self.write(self.motion.result())


REFLEX_POLICIES = ("learned", "innate")
"""When :class:`StopArmOnReflex` stops the arm: ``learned``, when the agent has learned to
(``Services.stop_on_reflex``, which fine-tuning learns; None: the body's own way); ``innate``,
as the body's reflex arc does (``reflex_stops_arm``)."""


class StopArmOnReflex(Leaf):
    """Guard of a moving leaf (the first child of a ``Selector(memory=False)`` whose second is
    the mover): SUCCESS, having stopped the arm where it is while the fingers close, when the
    running motion's last event was the Palmar reflex and the ``policy`` says the arm stops
    then; FAILURE otherwise, so that the motion goes on."""

    reads = ("motion",)

    ports = {"policy": Port(str, "learned", "learned: stop as the agent learned to (none learned: as "
                            "the body does); innate: as the body's reflex arc does", choices=REFLEX_POLICIES)}

    def update(self) -> Status:
        motion = self.get("motion") if self.has("motion") else None
        if motion is None or not motion.at_reflex:
            return Status.FAILURE
        learned = self.services.stop_on_reflex
        stops = self.services.agent.reflex_stops_arm if self.policy == "innate" or learned is None \
            else bool(learned)
        if not stops:
            return Status.FAILURE
        motion.halt("reflex")
        self.feedback_message = f"arm stopped before waypoint {motion.reached + 1}"
        return Status.SUCCESS


class MoveForwardWatching(MotionLeaf):
    """Follow the path (ending at q_final), watching the initial object masks for a significant
    change; stop at the first change.  With ``resume``, first repeat the motion up to where the
    previous pass stopped, ignoring changes, then continue watching.  At the learned pace
    (``learned.speed``; none learned: the body's own), as :class:`ReturnHome` is."""

    reads = ("path", "q_final", "approach", "wrist", "home_senses", "objects", "forward")
    writes = ("forward", "forward_frames", "motion")

    ports = {"resume": Port(bool, False, "first repeat the motion up to where the last pass stopped, "
                            "ignoring changes")}

    def start(self) -> Motion:
        g = self.services.graph
        path = self.get("path")
        if self.has("approach"):  # pre-shaped: the whole path, then q*_p and q*_f
            waypoints = [g.q[n] for n in path[1:]] + list(self.get("approach"))
        else:
            waypoints = [g.q[n] for n in path[1:-1]] + [self.get("q_final")]
        waypoints = with_wrist(self, waypoints)
        self._home = self.get("home_senses").rgb
        self._masks = [o.mask for o in self.get("objects").values()]
        self._ignore_until = self.get("forward")["stopped_at"] if self.resume else -1
        self._change_at, self._frames, self._last = None, [], len(waypoints) - 1
        return self.services.agent.start_motion(waypoints, self.services.aperture, percepts=True,
                                                **speed_kwargs(self.services.learned.speed))

    def on_event(self, event: MotionEvent) -> None:
        if event.kind != "waypoint":
            return
        self._frames.append(event.senses.rgb)
        if event.index > self._ignore_until and \
                _changed(self._home, event.senses.rgb, self._masks, self.services.watch):
            self._change_at = event.index
            self.motion.halt("callback")

    def write(self, res: MoveResult) -> None:
        last, frames = self._last, self._frames
        # the final motion ends at the final pose, or where the reflex stopped it on the way
        final_motion = res.reached == last or (res.stopped_by == "reflex" and res.reached == last - 1)
        forward = {"waypoints": last + 1, "stopped_at": res.reached,
                   "change_at": self._change_at, "reached_final": bool(final_motion),
                   "reflex": res.reflex_fired, "stopped_by": res.stopped_by,
                   "aperture_end": float(res.final.aperture) if res.final is not None else None,
                   "passes": (self.get("forward")["passes"] + 1) if self.resume else 1,
                   "q_end": res.q_end}
        if self.resume:
            forward["reflex"] = forward["reflex"] or self.get("forward")["reflex"]
        if res.final is not None and (not frames or res.final.rgb is not frames[-1]):
            frames.append(res.final.rgb)
        self.set("forward", forward)
        self.set("forward_frames", frames)
        self.feedback_message = f"stopped at {res.reached}/{last} ({res.stopped_by})"


class ReturnHome(MotionLeaf):
    """Retrace the path from where the arm stopped back to home; with ``watch`` keep the
    percept P'' at every node of the return (for the grasp check)."""

    reads = ("path", "forward", "wrist")
    writes = ("returned", "motion")

    ports = {"watch": Port(bool, False, "keep the percept P'' at every node of the return (for the "
                           "grasp check)")}

    def start(self) -> Motion:
        g = self.services.graph
        path, fwd = self.get("path"), self.get("forward")
        # waypoint k of the forward motion is path node k + 1; retrace the nodes passed
        self._nodes = list(reversed(path[:min(fwd["stopped_at"] + 2, len(path))]))
        return self.services.agent.start_motion(with_wrist(self, [g.q[n] for n in self._nodes]),
                                                self.services.aperture, record=self.watch,
                                                **speed_kwargs(self.services.learned.speed))

    def write(self, res: MoveResult) -> None:
        self.set("returned", {"nodes": self._nodes, "reached_home": res.reached == len(self._nodes) - 1,
                              "senses": res.senses})


class CheckGrasp(Leaf):
    """Does the target move with the hand on the way home?  At each node of the return the
    node's stored hand mask and depth range are compared with the target's current ones.

    The paper's rule (``held_strict``): they intersect at every node (no ``touch_px`` margin).
    A node whose hand was never seen in babbling, or where the target is hidden (often behind
    the arm that carries it), fails that rule without any evidence that the block was left
    behind; in this simulation that rejected most grasps the block really made home in.  The
    rule used (``held``): the target is with the hand at home, the return got there, and at no
    node is it seen apart from the hand (a bumped block lies on the table, apart from every
    node's hand on the way, and placements keep blocks clear of the hand at rest).

    Seeing it apart counts only when enough of the target is in view: at least
    ``seen_fraction`` of the area it had at home before the motion.  A sliver of a carried
    block peeping past the arm lies off the stored hand mask without the block having left the
    hand, and a block left on the table is seen whole.  Such a node is "target mostly hidden";
    a sliver that does meet the hand is still seen with it.

    A target the perception does not find among the objects may be what the hand holds
    (``Perception.held_object``, by where the node's palm was seen in babbling): a backend that
    sees in depth alone cannot tell a held block from the arm otherwise.

    The target meets the stored hand mask when it comes within ``touch_px`` pixels of it: a
    carried block lies against the fingers, and the stored mask was seen with the wrist at the
    node's own roll, not the grasp's, so the fingers' outline differs by a pixel or two (the gap,
    up to 8 px, is recorded per node as ``gap_px``)."""

    reads = ("returned", "target")
    writes = ("grasp_check",)

    seen_fraction = 0.5
    touch_px = 2

    def update(self) -> Status:
        from ppsframework.graph import depth_overlaps

        g, per = self.services.graph, self.services.perception
        target = self.get("target")
        ret, label = self.get("returned"), target.label
        enough = self.seen_fraction * float(target.mask.sum())
        per_node, why, seen, gaps = [], [], [], []
        for n, senses in zip(ret["nodes"], ret["senses"]):
            gap = None
            objs = {o.label: o for o in per.objects(senses)}
            t = objs.get(label)
            if t is None and g.has_view[n] and hasattr(per, "held_object"):
                t = per.held_object(senses, g.palm.get(n))  # seen only as what the hand holds
            seen.append(0 if t is None else int(t.mask.sum()))
            if t is None:
                why.append("target not seen")
            elif not g.has_view[n]:
                why.append("node has no view")
            else:
                gap = _mask_gap(g, n, t.mask)
                mask_meets = 0 <= gap <= self.touch_px
                depth_meets = bool(depth_overlaps(g.d_hand[n:n + 1], t.d_range)[0])
                if mask_meets and depth_meets:
                    why.append("with the hand")
                elif seen[-1] < enough:
                    why.append("target mostly hidden")
                else:
                    why.append("depth apart" if mask_meets else "mask apart")
            per_node.append(why[-1] == "with the hand")
            gaps.append(gap)
        strict = bool(per_node) and all(per_node) and all(x == 0 for x in gaps) and ret["reached_home"]
        apart = any(w in ("mask apart", "depth apart") for w in why)
        held = bool(per_node) and per_node[-1] and not apart and ret["reached_home"]
        self.set("grasp_check", {"per_node": per_node, "why": why, "held": held,
                                 "held_strict": strict, "target_px": seen, "gap_px": gaps})
        return Status.SUCCESS


def _mask_gap(g, node: int, mask: np.ndarray, most: int = 8) -> int:
    """How many pixels of growth (4-connected steps) the target mask needs to meet the node's
    stored hand mask: 0 when they share a pixel, -1 when more than ``most``."""
    from scipy.ndimage import binary_dilation

    grown = mask
    for r in range(most + 1):
        if g.hand.intersects(grown, np.array([node]))[0]:
            return r
        grown = binary_dilation(grown)
    return -1


class ObserveOutcome(Leaf):
    """At home: each initial object's IOU with its final mask (a vanished object has IOU 0), and
    the learned detector's verdict (is the IOU in the rare cluster?)."""

    reads = ("objects",)
    writes = ("outcome",)

    def update(self) -> Status:
        s = self.services.agent.senses()
        final = {o.label: o for o in self.services.perception.objects(s)}
        ious = {label: (iou(o.mask, final[label].mask) if label in final else 0.0)
                for label, o in self.get("objects").items()}
        detector = self.services.learned.bump_detector
        bumps = {k: detector.is_rare(v) for k, v in ious.items()} if detector else {}
        self.set("outcome", {"ious": ious, "bumps": bumps, "aperture": float(s.aperture)})
        return Status.SUCCESS


class NeedsRetry(Leaf):
    """True when the pass stopped early on a change but the target's IOU is usual: the hand
    only occluded the block, so the rest of the trajectory has not been tried."""

    kind = "Condition"
    reads = ("forward", "outcome", "target")

    def update(self) -> Status:
        fwd, out = self.get("forward"), self.get("outcome")
        label = self.get("target").label
        if fwd["reached_final"] or fwd["change_at"] is None or out["bumps"].get(label, False):
            return Status.FAILURE
        if fwd["passes"] > self.services.max_retries:
            return Status.FAILURE
        return Status.SUCCESS


class TargetBumped(Leaf):
    """SUCCESS when the agent saw the target bumped: its IOU at home after the motion fell in the
    learned detector's rare cluster (after ObserveOutcome); FAILURE otherwise."""

    kind = "Condition"
    reads = ("outcome", "target")

    def update(self) -> Status:
        bumped = bool(self.get("outcome")["bumps"].get(self.get("target").label, False))
        return Status.SUCCESS if bumped else Status.FAILURE


class PalmarBumped(Leaf):
    """SUCCESS when the target was bumped and the Palmar reflex fired on the way (after
    ObserveOutcome); FAILURE otherwise."""

    kind = "Condition"
    reads = ("forward", "outcome", "target")

    def update(self) -> Status:
        bumped = bool(self.get("outcome")["bumps"].get(self.get("target").label, False))
        return Status.SUCCESS if bumped and bool(self.get("forward")["reflex"]) else Status.FAILURE


class Grasped(Leaf):
    """SUCCESS when the agent's verdict is a grasp: a Palmar bump whose target moved with the
    hand all the way home (after ClassifyReach); FAILURE otherwise."""

    kind = "Condition"
    reads = ("result",)

    def update(self) -> Status:
        return Status.SUCCESS if self.has("result") and self.get("result")["grasp"] else Status.FAILURE


class ClassifyReach(Leaf):
    """The agent's verdict: a bump anywhere on the trajectory; a bump at the final node (the
    final motion was completed, or stopped by the reflex); a Palmar bump (a bump during which
    the reflex closed the fingers, felt as a drop of aperture); a grasp (a Palmar bump whose
    target moved with the hand all the way home).  Outcome: miss, bump, palmar_bump or grasp."""

    reads = ("forward", "outcome", "target", "grasp_check")
    writes = ("result",)

    def update(self) -> Status:
        fwd, out = self.get("forward"), self.get("outcome")
        label = self.get("target").label
        bump = bool(out["bumps"].get(label, False))
        at_final = bump and fwd["reached_final"]
        palmar = bump and bool(fwd["reflex"])
        grasp = palmar and self.has("grasp_check") and self.get("grasp_check")["held"]
        outcome = "grasp" if grasp else "palmar_bump" if palmar else "bump" if bump else "miss"
        self.set("result", {"bump_any": bump, "bump_final": at_final, "iou": out["ious"].get(label, 0.0),
                            "palmar_bump": palmar, "grasp": bool(grasp), "outcome": outcome})
        return Status.SUCCESS


def cosine(a: np.ndarray, b: np.ndarray) -> float:
    """Cosine similarity of two vectors (0 when either is zero or undefined)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if not (np.isfinite(na) and np.isfinite(nb)) or na == 0 or nb == 0:
        return 0.0
    return float(np.dot(a, b) / (na * nb))


COSINE_BAND = 0.25
"""The band about the rule's cosine a tie-break chooses in when the rule has none: half the
step of the cosine table (``ppsframework.plugins.stages.grasp.COS_VALUES``)."""

TIE_BREAKS = ("cosine", "longest_g")
"""How the cosine choice picks among the candidates (``ChooseByCosine`` in ``actions/skills/common.xml``): ``cosine``, the one whose C(g_f, o) is
nearest the rule (the paper); ``longest_g``, among those whose cosine lies within the rule's
``band`` (the cosine table's own bin), the one whose gripper vector is longest in the image."""


class LimitFinalMotion(Leaf):
    """Candidate filter: with a learned final-motion limit, only the candidates whose palm is seen
    within that distance of the target's centre (u, v, d), while one is; without, all of them."""

    reads = ("candidates", "target")
    writes = ("candidates",)

    def update(self) -> Status:
        limit = self.services.learned.final_motion_limit
        if limit:
            cand = np.asarray(self.get("candidates"))
            near = cand[self.services.graph.centre_distances(self.get("target").centre)[cand] < limit]
            if len(near):
                self.set("candidates", near)
        return Status.SUCCESS


class DropShortGrippers(Leaf):
    """Candidate filter (beyond the paper): with a learned ``min_gripper_length``, the candidates
    whose gripper vector is seen shorter than it in (u, v, d) are left out while a longer one
    remains, a foreshortened gripper's cosine saying little; the plan records how many."""

    reads = ("candidates",)
    writes = ("candidates", "choice_notes")

    def update(self) -> Status:
        shortest = self.services.learned.min_gripper_length
        if shortest:
            cand = np.asarray(self.get("candidates"))
            long = cand[np.linalg.norm(self.services.graph.g[cand].astype(float), axis=1) >= shortest]
            self.set("choice_notes", {"short_g_dropped": int(len(cand) - len(long)) if len(long) else 0})
            if len(long):
                self.set("candidates", long)
        return Status.SUCCESS


class _CosineChooser(Leaf):
    """What the cosine choosers share: the cosine C(g, o) of every candidate with the target's
    major axis, the cosine sought (the rule's, or with learned ``approaches_by_shape`` the one
    learned on the object seen most like the target), the learned ``along``, and the plan a
    choice writes."""

    reads = ("candidates", "target", "situation", "choice_notes")
    writes = ("final_node", "q_final", "plan")

    def rule(self):
        rule = self.services.learned.approach
        if rule is None:
            raise LookupError(f"{self.name}: no approach rule learned (the stage's approach_from)")
        if rule.tie_break not in TIE_BREAKS:
            raise ValueError(f"learned approach tie_break = {rule.tie_break!r}; allowed: {', '.join(TIE_BREAKS)}")
        return rule

    def scored(self):
        """(candidates, their cosines, |cosine - sought|, along or None, the shape's plan fields)."""
        g, rule = self.services.graph, self.rule()
        cand = np.asarray(self.get("candidates"))
        o = self.get("target").o
        cos = np.array([cosine(g.g[n], o) for n in cand])
        wanted, along, shaped = rule.cosine, rule.along, {}
        by_shape = self.services.learned.approaches_by_shape
        if by_shape:  # the approach learned on the object seen most like this one (beyond the paper)
            e = min(by_shape, key=lambda a: float(np.linalg.norm(a.o - np.asarray(o, float))))
            wanted, along, shaped = e.cosine, e.along, {"cos_rule": e.cosine, "approach_shape": e.name}
        return cand, cos, np.abs(cos - wanted), along, shaped

    def choose(self, cand, cos, k: int, tie: str, near: dict, shaped: dict) -> Status:
        g = self.services.graph
        nf = int(cand[k])
        short = self.get("choice_notes") if self.has("choice_notes") else {}
        plan = {"selection": "cosine", "final_node": nf, "cos_gf_o": float(cos[k]), "tie_break": tie, **near, **shaped,
                **short,
                "g_f_image_length": float(np.linalg.norm(g.g[nf, :2])),
                "centre_features": {name: float(f(g, self.get("situation"))[nf])
                                    for name, f in self.services.features.items() if f.kind == "centre"}}
        self.set("final_node", nf)
        self.set("q_final", g.q[nf].copy())
        self.set("plan", plan)
        self.feedback_message = f"n_f {nf} ({tie})"
        return Status.SUCCESS


class ChooseAlong(_CosineChooser):
    """Chooser (beyond the paper): with a learned ``along`` (the rule's, or the shape's), the
    candidate whose gripper vector reaches furthest along it in the image (g_f's (u, v) projected
    on along's; the disparity part is left out, as ``longest_g`` leaves it out).  FAILURE when no
    along is learned, so that the next chooser decides."""

    def update(self) -> Status:
        cand, cos, _score, along, shaped = self.scored()
        if along is None:
            return Status.FAILURE
        uv = np.asarray(along, float)[:2]
        reach = self.services.graph.g[cand, :2].astype(float) @ (uv / np.linalg.norm(uv))
        k = int(np.argmax(np.where(np.isfinite(reach), reach, -np.inf)))
        return self.choose(cand, cos, k, "along", {}, {**shaped, "along_reach": float(reach[k])})


class ChooseNearExample(_CosineChooser):
    """Chooser (beyond the paper): among the candidates whose cosine lies within the rule's band
    of the one sought, the one whose final pose (its pose once corrected onto the target,
    :func:`corrected_pose`; every joint but the wrist roll) is nearest a past success's final
    pose (the learned wrist examples): the approach the agent has seen work, and the pose whose
    nearest example's roll is the most likely to serve.  FAILURE with no example or no
    candidate in the band."""

    def update(self) -> Status:
        rule = self.rule()
        examples = self.services.learned.wrist_examples
        if not examples.any():
            return Status.FAILURE
        cand, cos, score, _along, shaped = self.scored()
        inside = np.nonzero(score <= (rule.band if rule.band is not None else COSINE_BAND))[0]
        if not len(inside):
            return Status.FAILURE
        g, info = self.services.graph, self.services.agent.info
        # each candidate's final pose as the correction will make it, to compare like with like:
        # an example's pose is the corrected pose of the trial that grasped
        centre = self.get("target").centre
        poses = np.array([corrected_pose(g, int(n), centre, info.limits) for n in cand[inside]])
        row, distance = examples.nearest_to_poses(poses, info.wrist_joint)
        k = int(inside[row])
        return self.choose(cand, cos, k, "near_examples", {"example_distance": distance}, shaped)


class ChooseLongestG(_CosineChooser):
    """Chooser: with the learned tie-break ``longest_g``, among the candidates whose cosine lies
    within the rule's band, the gripper vector seen longest in (u, v): g's disparity part is a
    difference of mean disparities of two overlapping masks and its image part the better
    measured one, so a short image vector is one the cosine cannot be trusted on (a gripper
    pointing along the line of sight).  FAILURE with another tie-break or none in the band."""

    def update(self) -> Status:
        rule = self.rule()
        if rule.tie_break != "longest_g":
            return Status.FAILURE
        cand, cos, score, _along, shaped = self.scored()
        inside = np.nonzero(score <= rule.band)[0]
        if not len(inside):
            return Status.FAILURE
        k = int(inside[np.argmax(np.linalg.norm(self.services.graph.g[cand[inside], :2].astype(float), axis=1))])
        return self.choose(cand, cos, k, "longest_g", {}, shaped)


class ChooseCosine(_CosineChooser):
    """Chooser (the paper's): the candidate whose gripper vector makes the cosine sought with the
    target's major axis o (the paper: |C(g_f, o)| minimal, i.e. fingers across the block)."""

    def update(self) -> Status:
        cand, cos, score, _along, shaped = self.scored()
        return self.choose(cand, cos, int(np.argmin(score)), self.rule().tie_break, {}, shaped)


class Preshape(Leaf):
    """q*_p = q*_f moved back along the gripper vector by the learned length in image space
    (the paper uses Ĵ⁺(n_f) once; here in short steps, each through the damped pseudo-inverse of
    the Jacobian at the nearest node, so a long translation stays on the hand's real path); the
    path will end home -> n_n (the node nearest q*_p) -> q*_p -> q*_f."""

    reads = ("final_node", "q_final", "plan", "situation")
    writes = ("approach", "path_goal", "plan")

    def update(self) -> Status:
        g = self.services.graph
        nf = self.get("final_node")
        length = float(self.services.learned.approach.preshape_length)
        gf = g.g[nf].astype(float)
        norm = np.linalg.norm(gf)
        q_f = np.asarray(self.get("q_final"), float)
        if g.jacobian(nf)[2] == 0 or not np.isfinite(norm) or norm == 0:
            return Status.FAILURE
        q_p = g.translated_q(q_f, -length * gf / norm, limits=self.services.agent.info.limits)
        # n_n: the node nearest q*_p among those whose hand would not already meet the target
        # (visiting such a node would bump the block before the approach)
        d = np.linalg.norm(g.q - q_p, axis=1)
        if self.has("situation"):
            s = self.get("situation")
            d[g.candidates(s.target_mask, s.target_depth, which="hand")] = np.inf
        n_n = int(np.argmin(d))
        plan = dict(self.get("plan"))
        plan.update({"q_preshape": q_p.tolist(), "preshape_node": n_n, "preshape_length": length})
        self.set("approach", [q_p, q_f])
        self.set("path_goal", n_n)
        self.set("plan", plan)
        return Status.SUCCESS


class WristFromExamples(Leaf):
    """The wrist roll's value for the whole trajectory: copied from the nearest past success
    (distance over the other joints of q*_f).  With ``by_shape`` > 0 (beyond the paper) the
    distance adds ``by_shape`` times the distance between the target's major-axis vector o and
    the one seen at the example (image px and disparity), so that an object seen differently (a
    block lying down) takes its roll from examples on objects seen like it; examples with no o
    recorded are then left out, unless none has one."""

    reads = ("q_final", "plan", "target")
    writes = ("wrist", "plan")

    ports = {"by_shape": Port(float, 0.0, "the weight of the distance between major-axis vectors o "
                              "beside the joints' (0: joints only; beyond the paper)", minimum=0.0)}

    def update(self) -> Status:
        q = np.asarray(self.get("q_final"), float)
        o = np.asarray(self.get("target").o, float) if self.by_shape and self.has("target") else None
        nearest = self.services.learned.wrist_examples.nearest_roll(q, self.services.agent.info.wrist_joint, o,
                                                                    self.by_shape)
        if nearest is None:
            self.feedback_message = "no example grasp yet"
            return Status.SUCCESS
        k, wrist, dist_o = nearest
        shaped = {"wrist_shape_distance": dist_o} if dist_o is not None else {}
        plan = dict(self.get("plan"))
        plan.update({"wrist": wrist, "wrist_example": k, **shaped})
        self.set("wrist", float(wrist))
        self.set("plan", plan)
        return Status.SUCCESS


class OffsetTarget(Leaf):
    """Aim at the perceived centre moved by a learned offset, in units of the target's
    major-axis length (u, v, d components)."""

    reads = ("target", "situation")
    writes = ("target",)

    def update(self) -> Status:
        off = self.services.learned.target_offset
        if not off:
            return Status.SUCCESS
        t = self.get("target")
        from dataclasses import replace

        # every component in major-axis lengths (image px; disparity is in px too, so the
        # paper's "d by an eighth of the major axis" is the same length along the depth axis)
        length = float(np.linalg.norm(t.o[:2]))
        moved = replace(t, centre=t.centre + np.asarray(off, float) * length)
        self.set("target", moved)
        return Status.SUCCESS


def leaf_classes() -> dict[str, type]:
    """Every concrete leaf class of this module by class name (the built-in leaves)."""
    abstract = (Leaf, MotionLeaf)
    return {name: cls for name, cls in inspect.getmembers(sys.modules[__name__], inspect.isclass)
            if issubclass(cls, Leaf) and cls not in abstract and cls.__module__ == __name__}

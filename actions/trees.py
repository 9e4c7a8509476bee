"""Tree factories for the Explore and Reach skills, built from the leaves in ``behaviours``.

A stage differs from the one before by the tree it builds (these factories' arguments) and the
learned choices it hands in through ``Services.learned``.
"""
from __future__ import annotations

from pathlib import Path

import py_trees

from actions import behaviours as b
from actions.services import Services


def reflex_guarded(move: b.MotionLeaf, policy: str = "learned") -> py_trees.behaviour.Behaviour:
    """``move`` under the Palmar reflex's guard: a ``Selector(memory=False)`` that asks the guard
    (:class:`~actions.behaviours.StopArmOnReflex`) before each step of the motion, so that when
    the reflex fires and the arm is to stop, the guard stops it and preempts the move."""
    return py_trees.composites.Selector(move.name + "Guarded", memory=False,
                                        children=[b.StopArmOnReflex(move.name + "ReflexGuard", policy), move])


def retry_if_occluded(max_retries: int, prefix: str = "") -> py_trees.behaviour.Behaviour:
    """Up to ``max_retries`` times: if the hand only occluded the target, repeat the motion up to
    where it stopped (ignoring changes), continue watching, return and look again.  ``prefix``
    goes before every node's name (a tree that uses this twice keeps its names distinct)."""
    if max_retries == 0:  # no retry (py_trees' Repeat with num_success=0 would never succeed)
        return b.Succeed(prefix + "NoRetry")
    seq = py_trees.composites.Sequence(prefix + "Retry", memory=True)
    seq.add_children([b.NeedsRetry(prefix + "NeedsRetry"),
                      reflex_guarded(b.MoveForwardWatching(prefix + "ResumeForward", resume=True)),
                      reflex_guarded(b.ReturnHome(prefix + "ReturnHomeAgain", watch=True), "innate"),
                      b.ObserveOutcome(prefix + "ObserveOutcomeAgain")])
    maybe = py_trees.composites.Selector(prefix + "MaybeRetry", memory=True,
                                         children=[seq, b.Succeed(prefix + "NoRetry")])
    return py_trees.decorators.Repeat(prefix + "RetryIfOccluded", child=maybe, num_success=max_retries)


def choose_by_cosine(near_examples: bool = False, near_band: float = 0.0) -> py_trees.behaviour.Behaviour:
    """n_f by the learned approach: the candidate filters (the final-motion limit, the shortest
    gripper worth choosing), then the first chooser that applies: the learned ``along``, with
    ``near_examples`` the pose nearest a past success within the band (``near_band``; 0: the
    rule's), the learned tie-break ``longest_g`` within the rule's band, and last the paper's
    cosine."""
    choosers = [b.ChooseAlong("ChooseAlong"),
                *([b.ChooseNearExample("ChooseNearExample", band=near_band)] if near_examples else []),
                b.ChooseLongestG("ChooseLongestG"), b.ChooseCosine("ChooseCosine")]
    return py_trees.composites.Sequence("ChooseByCosine", memory=True, children=[
        b.LimitFinalMotion("LimitFinalMotion"), b.DropShortGrippers("DropShortGrippers"),
        py_trees.composites.Selector("ChooseAmongCandidates", memory=True, children=choosers)])


def create_explore_tree() -> py_trees.behaviour.Behaviour:
    """Observe the blocks, go to a random node by the shortest path, stop on a change, return,
    compare masks (the observe_bumps procedure)."""
    root = py_trees.composites.Sequence("Explore", memory=True)
    root.add_children([b.ObserveScene("ObserveScene"),
                       b.ChooseFinalNode("RandomFinalNode", mode="random"),
                       b.PlanPath("ShortestPath"),
                       reflex_guarded(b.MoveForwardWatching("MoveForwardWatching")),
                       reflex_guarded(b.ReturnHome("ReturnHome"), "innate"),
                       b.ObserveOutcome("ObserveOutcome")])
    return root


SELECTIONS = ("random", "candidates", "nearest")


def create_reach_tree(selection: str = "random", jacobian: bool = False,
                      retries: int = 12, label: str | None = None,
                      push: bool = False, avoid_obstacles: bool = False) -> py_trees.behaviour.Behaviour:
    """Reach: ``random`` final node; ``candidates`` (random among the learned candidates, path
    avoiding the target); ``nearest`` (the candidate the learned centre feature ranks first);
    ``jacobian`` adds the local-Jacobian correction of the final pose; ``push`` carries the
    final motion on through the target by the learned length (beyond the paper);
    ``avoid_obstacles`` keeps the final node's hand and every edge of the path off the other
    objects seen at home (beyond the paper)."""
    if selection not in SELECTIONS:
        raise ValueError(f"reach selection {selection!r}; allowed: {', '.join(SELECTIONS)}")
    name = "Reach" + {"random": "Random", "candidates": "Candidates", "nearest": "Nearest"}[selection]
    root = py_trees.composites.Sequence(name + ("Jacobian" if jacobian else "") + ("Push" if push else "")
                                        + ("AvoidObstacles" if avoid_obstacles else ""), memory=True)
    children = [b.ObserveScene("ObserveScene"), b.SelectTarget("SelectTarget", label=label)]
    if selection == "random":
        children.append(b.ChooseFinalNode("RandomFinalNode", mode="random"))
    else:
        children.append(b.SelectCandidates("SelectCandidates"))
        if avoid_obstacles:
            children.append(b.AvoidObstacles("AvoidObstacles"))
        mode = "random_candidate" if selection == "candidates" else "feature"
        children.append(b.ChooseFinalNode("ChooseByFeature" if mode == "feature" else "RandomCandidate",
                                          mode=mode))
    if jacobian:
        children.append(b.CorrectWithJacobian("CorrectWithJacobian"))
    children.append(b.PlanPath("PlanPath", avoid_target=selection != "random", avoid_obstacles=avoid_obstacles))
    if push:
        children.append(b.PushThrough("PushThrough"))
    children += act_and_classify(retries)
    root.add_children(children)
    return root


def act_and_classify(retries: int, prefix: str = "") -> list:
    """Move watching, come back watching the target, look again, retry after occlusions,
    check for a grasp and classify: the tail every reach and grasp shares.  ``prefix`` goes
    before every node's name, so that a tree composing it twice (a second attempt, say) has
    distinct names and a record's ``failed_at`` says which one failed."""
    return [reflex_guarded(b.MoveForwardWatching(prefix + "MoveForwardWatching")),
            reflex_guarded(b.ReturnHome(prefix + "ReturnHome", watch=True), "innate"),
            b.ObserveOutcome(prefix + "ObserveOutcome"),
            retry_if_occluded(retries, prefix),
            b.CheckGrasp(prefix + "CheckGrasp"),
            b.ClassifyReach(prefix + "Classify")]


def create_grasp_tree(approach: str = "cosine", preshape: bool = True, wrist: bool = False,
                      offset: bool = False, retries: int = 12,
                      label: str | None = None, avoid_obstacles: bool = False,
                      near_examples: bool = False, near_band: float = 0.0,
                      wrist_by_shape: float = 0.0) -> py_trees.behaviour.Behaviour:
    """Grasp: candidates by the learned criterion; n_f by the learned cosine rule (or the
    nearest, ``approach="nearest"``); optionally an offset aim point; the Jacobian correction;
    optionally the wrist roll of the nearest past success; optionally a pre-shape pose;
    ``avoid_obstacles`` as for Reach; ``near_examples``: among the candidates the cosine rule
    admits (or within ``near_band`` of it), the pose nearest a past success; ``wrist_by_shape``:
    the wrist's example chosen by the target's major axis too (beyond the paper)."""
    if approach not in ("cosine", "nearest"):
        raise ValueError(f"grasp approach {approach!r}; allowed: cosine, nearest")
    name = "Grasp" + approach.capitalize() + ("Preshape" if preshape else "") + \
        ("Wrist" if wrist else "") + ("Offset" if offset else "") + ("AvoidObstacles" if avoid_obstacles else "") + \
        ("NearExamples" if near_examples else "")
    root = py_trees.composites.Sequence(name, memory=True)
    children = [b.ObserveScene("ObserveScene"), b.SelectTarget("SelectTarget", label=label),
                b.SelectCandidates("SelectCandidates"),
                *([b.AvoidObstacles("AvoidObstacles")] if avoid_obstacles else []),
                choose_by_cosine(near_examples, near_band) if approach == "cosine"
                else b.ChooseFinalNode("ChooseByFeature", mode="feature")]
    if offset:
        children.append(b.OffsetTarget("OffsetTarget"))
    children.append(b.CorrectWithJacobian("CorrectWithJacobian"))
    if wrist:
        children.append(b.WristFromExamples("WristFromExamples", by_shape=wrist_by_shape))
    if preshape:
        children.append(b.Preshape("Preshape"))
    children += [b.PlanPath("PlanPath", avoid_target=True, avoid_obstacles=avoid_obstacles),
                 *act_and_classify(retries)]
    root.add_children(children)
    return root


MAX_TICKS = 100_000

#: A status as one letter of a tick trace.
STATUS_LETTERS = {py_trees.common.Status.SUCCESS: "S", py_trees.common.Status.FAILURE: "F",
                  py_trees.common.Status.RUNNING: "R", py_trees.common.Status.INVALID: "I"}


class TickTrace(py_trees.visitors.VisitorBase):
    """What each node of a tree returned, tick by tick, kept compactly for a trial's record.

    :meth:`as_record` gives ``{"ticks": N, "nodes": [[depth, name, statuses], ...]}``: every node
    that ran, in the tree's order from the root down (depth 0 the root), ``statuses`` its results
    in the ticks it ran, run-length coded: ``"R*12,S"`` is RUNNING in twelve ticks, then SUCCESS.
    A retry shows as a leaf that ran more than once (``"S,S"``), a fallback taken as a first child
    that failed before its sibling ran, a guard that fired as the guard's SUCCESS."""

    def __init__(self, root: py_trees.behaviour.Behaviour):
        super().__init__(full=False)
        self.order: list[tuple[int, py_trees.behaviour.Behaviour]] = []

        def walk(node, depth):
            self.order.append((depth, node))
            for child in node.children:
                walk(child, depth + 1)

        walk(root, 0)
        self.runs: dict = {node.id: [] for _, node in self.order}
        self.ticks = 0
        self._this_tick: dict = {}

    def run(self, behaviour: py_trees.behaviour.Behaviour) -> None:
        self._this_tick[behaviour.id] = behaviour.status

    def end_tick(self) -> None:
        self.ticks += 1
        for node_id, status in self._this_tick.items():
            runs = self.runs.setdefault(node_id, [])
            letter = STATUS_LETTERS[status]
            if runs and runs[-1][0] == letter:
                runs[-1][1] += 1
            else:
                runs.append([letter, 1])
        self._this_tick = {}

    def as_record(self) -> dict:
        nodes = [[depth, node.name, ",".join(f"{s}*{n}" if n > 1 else s for s, n in self.runs[node.id])]
                 for depth, node in self.order if self.runs[node.id]]
        return {"ticks": self.ticks, "nodes": nodes}
"""A trial's tree that has not finished after this many ticks is an error (a leaf that never
stops returning RUNNING)."""


def run_tree(root: py_trees.behaviour.Behaviour, services: Services) -> dict:
    """Set up and tick ``root`` to completion; return the trial's blackboard values, its
    ``status`` and, when it failed, ``failed_at``: the leaf whose failure failed the tree."""
    py_trees.blackboard.Blackboard.storage.clear()
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup(services=services)
    tracer = TickTrace(root)
    tree.visitors.append(tracer)
    done = (py_trees.common.Status.SUCCESS, py_trees.common.Status.FAILURE)
    for _ in range(MAX_TICKS):
        tree.tick()
        tracer.end_tick()
        if root.status in done:
            break
    else:
        tip = root.tip()
        raise RuntimeError(f"tree {root.name} still running after {MAX_TICKS} ticks "
                           f"(at {tip.name if tip else '?'}: {tip.feedback_message if tip else ''})")
    out = {k[len(b.NS):]: v for k, v in py_trees.blackboard.Blackboard.storage.items()
           if k.startswith(b.NS)}
    out["status"] = root.status.value
    out["trace"] = tracer.as_record()
    out["failed_at"] = None
    if root.status == py_trees.common.Status.FAILURE:
        node = failed_leaf(root)
        out["failed_at"] = f"{node.name}: {node.feedback_message}"
    return out


def failed_leaf(root: py_trees.behaviour.Behaviour) -> py_trees.behaviour.Behaviour:
    """Follow a failed tree down to the leaf that failed it: at each composite its last failed
    child (a sequence stops at its failed child; a selector fails after its last)."""
    node = root
    while node.children:
        failed = [c for c in node.children if c.status == py_trees.common.Status.FAILURE]
        if not failed:
            break
        node = failed[-1]
    return node


def write_tree(root: py_trees.behaviour.Behaviour, out_dir: Path, name: str) -> None:
    """The tree as text, as Graphviz dot and, when every node has an XML form, as a
    BehaviorTree.CPP XML file (loadable by the ``tree`` stage), into ``out_dir``."""
    from actions.tree_xml import TreeFileError, tree_to_xml

    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / f"{name}.txt").write_text(py_trees.display.unicode_tree(root) + "\n")
    (out_dir / f"{name}.dot").write_text(py_trees.display.dot_tree(root).to_string())
    try:
        (out_dir / f"{name}.xml").write_text(tree_to_xml(root))
    except TreeFileError:
        pass  # a node of the user's own with no XML form: the text and dot still show the tree

"""The built-in skills, Explore, Reach and Grasp: BehaviorTree.CPP v4 files in ``actions/skills/``
(the file is the skill), built with a stage's arguments.

A stage differs from the one before by the arguments it builds its skill with (these functions'
parameters, the file's ``<TreeNodesModel>`` arguments) and the learned choices it hands in through
``Services.learned``.  What the Python adds to a file: the checks of a stage's values before any
work, and the root's name, which says the variant (``GraspCosinePreshapeWrist``) in records,
summaries and ``trees/``.
"""
from __future__ import annotations

from pathlib import Path

import py_trees

from ppsframework.actions import behaviours as b
from ppsframework.actions.services import Services
from ppsframework.actions.tree_xml import load_tree

#: Where the built-in skills' files are.
SKILLS = Path(__file__).resolve().parent / "skills"


def load_skill(file: str, arguments: dict | None = None, tree_id: str | None = None,
               name: str | None = None) -> py_trees.behaviour.Behaviour:
    """The tree ``tree_id`` (default: the file's main tree) of the built-in skill ``file``
    (in :data:`SKILLS`), with ``arguments``; ``name`` renames its root."""
    root = load_tree(SKILLS / file, b.leaf_classes(), tree_id, arguments)
    if name:
        root.name = name
    return root


def create_explore_tree() -> py_trees.behaviour.Behaviour:
    """Observe the blocks, go to a random node by the shortest path, stop on a change, return,
    compare masks (the observe_bumps procedure; ``skills/explore.xml``)."""
    return load_skill("explore.xml")


SELECTIONS = ("random", "candidates", "nearest")
APPROACHES = ("cosine", "nearest")


def create_reach_tree(selection: str = "random", jacobian: bool = False,
                      retries: int = 12, label: str | None = None,
                      push: bool = False, avoid_obstacles: bool = False) -> py_trees.behaviour.Behaviour:
    """Reach (``skills/reach.xml``): ``random`` final node; ``candidates`` (random among the
    learned candidates, path avoiding the target); ``nearest`` (the candidate the learned centre
    feature ranks first); ``jacobian`` adds the local-Jacobian correction of the final pose;
    ``push`` carries the final motion on through the target by the learned length (beyond the
    paper); ``avoid_obstacles`` keeps the final node's hand and every edge of the path off the
    other objects seen at home (beyond the paper)."""
    if selection not in SELECTIONS:
        raise ValueError(f"reach selection {selection!r}; allowed: {', '.join(SELECTIONS)}")
    name = "Reach" + selection.capitalize() + ("Jacobian" if jacobian else "") + ("Push" if push else "") + \
        ("AvoidObstacles" if avoid_obstacles else "")
    return load_skill("reach.xml", {"selection": selection, "jacobian": jacobian, "retries": retries,
                                    "target": label, "push": push, "avoid_obstacles": avoid_obstacles}, name=name)


def act_and_classify(retries: int, prefix: str = "") -> list:
    """The tail every reach and grasp shares (``ActAndClassify`` of ``skills/common.xml``), as
    its nodes: move watching, come back watching the target, look again, retry after
    occlusions, check for a grasp and classify.  ``prefix`` goes before every node's name, so
    that a tree composing it twice (a second attempt, say) has distinct names and a record's
    ``failed_at`` says which one failed."""
    tail = load_skill("common.xml", {"retries": retries}, tree_id="ActAndClassify")
    for node in tail.iterate():
        node.name = prefix + node.name
    kids = list(tail.children)
    tail.remove_all_children()
    return kids


def create_grasp_tree(approach: str = "cosine", preshape: bool = True, wrist: bool = False,
                      offset: bool = False, retries: int = 12,
                      label: str | None = None, avoid_obstacles: bool = False,
                      near_examples: bool = False,
                      wrist_by_shape: float = 0.0) -> py_trees.behaviour.Behaviour:
    """Grasp (``skills/grasp.xml``): candidates by the learned criterion; n_f by the learned
    cosine rule (or the nearest, ``approach="nearest"``); optionally an offset aim point; the
    Jacobian correction; optionally the wrist roll of the nearest past success; optionally a
    pre-shape pose; ``avoid_obstacles`` as for Reach; ``near_examples``: among the candidates the
    cosine rule admits, the pose nearest a past success;
    ``wrist_by_shape``: the wrist's example chosen by the target's major axis too (beyond the
    paper)."""
    if approach not in APPROACHES:
        raise ValueError(f"grasp approach {approach!r}; allowed: {', '.join(APPROACHES)}")
    name = "Grasp" + approach.capitalize() + ("Preshape" if preshape else "") + \
        ("Wrist" if wrist else "") + ("Offset" if offset else "") + ("AvoidObstacles" if avoid_obstacles else "") + \
        ("NearExamples" if near_examples else "")
    return load_skill("grasp.xml", {"approach": approach, "preshape": preshape, "wrist": wrist, "offset": offset,
                                    "retries": retries, "target": label, "avoid_obstacles": avoid_obstacles,
                                    "near_examples": near_examples,
                                    "wrist_by_shape": float(wrist_by_shape)}, name=name)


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
    from ppsframework.actions.tree_xml import TreeFileError, tree_to_xml

    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / f"{name}.txt").write_text(py_trees.display.unicode_tree(root) + "\n")
    (out_dir / f"{name}.dot").write_text(py_trees.display.dot_tree(root).to_string())
    try:
        (out_dir / f"{name}.xml").write_text(tree_to_xml(root))
    except TreeFileError:
        pass  # a node of the user's own with no XML form: the text and dot still show the tree

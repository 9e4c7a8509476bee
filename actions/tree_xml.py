"""Trees as BehaviorTree.CPP v4 XML files, the files BT.CPP loads and Groot2 edits: read into
py_trees trees with BT.CPP's semantics, and written from any tree built of registered leaves and
the control nodes below, each file with a ``<TreeNodesModel>`` that declares every leaf and its
typed ports.

The control nodes, and what each is in py_trees (``docs/extending.md`` has the table):

=====================================================  ===============================================
BehaviorTree.CPP v4                                    py_trees
=====================================================  ===============================================
``Sequence``                                           ``Sequence(memory=True)``
``ReactiveSequence``                                   ``Sequence(memory=False)``
``SequenceWithMemory``                                 :class:`actions.control.SequenceWithMemory`
``Fallback``                                           ``Selector(memory=True)``
``ReactiveFallback``                                   ``Selector(memory=False)``
``Parallel success_count= failure_count=``             :class:`actions.control.Parallel` (written from
                                                       py_trees' ``Parallel``: SuccessOnOne is 1 / 1,
                                                       SuccessOnAll -1 / 1)
``Inverter``                                           ``decorators.Inverter``
``ForceSuccess``, ``ForceFailure``                     ``FailureIsSuccess``, ``SuccessIsFailure``
``RetryUntilSuccessful num_attempts=``                 ``Retry(num_failures=num_attempts)``
``Repeat num_cycles=``                                 ``Repeat(num_success=num_cycles)``
``KeepRunningUntilFailure``                            ``SuccessIsRunning``
``AlwaysSuccess``, ``AlwaysFailure``                   ``behaviours.Success``, ``behaviours.Failure``
``SubTree ID=``                                        the tree of that ID, in place
=====================================================  ===============================================

Every other element is a registered leaf (``pps-plugins`` lists them), its attributes other than
``name`` its input ports (:class:`actions.behaviours.Port`): checked by type, range and choice
when the file is read, before any trial, and an error names the file, line, node path,
attribute and what is allowed, with the nearest known name for a misspelt one.  The leaves
exchange data through the trial's blackboard (``/trial/``), not through ``{key}`` remappings.
A node keeps the ``name`` the file gives it; one without gets its tag (numbered when repeated),
so that records stay deterministic.  Files in py_trees' own dialect (``Sequence memory=``,
``Parallel policy=``, ``Repeat num_success=``, ...) are refused naming the BT.CPP form.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable
from xml.parsers import expat

import py_trees
from py_trees import decorators as dec

from actions import control
from actions.behaviours import Leaf, Port, PortError, did_you_mean

STRUCTURE = ("root", "BehaviorTree", "TreeNodesModel", "include")


class TreeFileError(ValueError):
    """An XML tree that cannot be built: names the file, the line, the node and what is allowed."""


@dataclass(frozen=True)
class Control:
    """A BT.CPP control node: its ports, how many children, and the py_trees node it builds."""

    build: Callable
    ports: dict = field(default_factory=dict)
    children: str = "many"  # many | one
    required: tuple = ()


def _count(doc: str, default=None) -> Port:
    return Port(int, default, doc)


CONTROLS: dict[str, Control] = {
    "Sequence": Control(lambda name, kids, _: py_trees.composites.Sequence(name, memory=True, children=kids)),
    "ReactiveSequence": Control(lambda name, kids, _: py_trees.composites.Sequence(name, memory=False, children=kids)),
    "SequenceWithMemory": Control(lambda name, kids, _: control.SequenceWithMemory(name, children=kids)),
    "Fallback": Control(lambda name, kids, _: py_trees.composites.Selector(name, memory=True, children=kids)),
    "ReactiveFallback": Control(lambda name, kids, _: py_trees.composites.Selector(name, memory=False, children=kids)),
    "Parallel": Control(lambda name, kids, a: control.Parallel(name, a["success_count"], a["failure_count"], kids),
                        {"success_count": _count("children that must succeed (-1: all)", -1),
                         "failure_count": _count("children whose failure fails it (-1: all)", 1)}),
    "Inverter": Control(lambda name, kids, _: dec.Inverter(name, kids[0]), children="one"),
    "ForceSuccess": Control(lambda name, kids, _: dec.FailureIsSuccess(name, kids[0]), children="one"),
    "ForceFailure": Control(lambda name, kids, _: dec.SuccessIsFailure(name, kids[0]), children="one"),
    "KeepRunningUntilFailure": Control(lambda name, kids, _: dec.SuccessIsRunning(name, kids[0]), children="one"),
    "RetryUntilSuccessful": Control(lambda name, kids, a: dec.Retry(name, kids[0], a["num_attempts"]),
                                    {"num_attempts": _count("attempts before it fails (-1: no limit)")},
                                    children="one", required=("num_attempts",)),
    "Repeat": Control(lambda name, kids, a: dec.Repeat(name, kids[0], a["num_cycles"]),
                      {"num_cycles": _count("successes before it succeeds (-1: no limit)")},
                      children="one", required=("num_cycles",)),
    "AlwaysSuccess": Control(lambda name, kids, _: py_trees.behaviours.Success(name), children="none"),
    "AlwaysFailure": Control(lambda name, kids, _: py_trees.behaviours.Failure(name), children="none"),
}

#: py_trees' dialect, as files written before BT.CPP v4's vocabulary have it: (tag, attribute) ->
#: what to write instead, by the attribute's value (None: whatever it is).
PY_TREES_DIALECT = {
    ("Sequence", "memory"): {"true": "<Sequence>", "false": "<ReactiveSequence>"},
    ("Fallback", "memory"): {"true": "<Fallback>", "false": "<ReactiveFallback>"},
    ("Selector", None): {"true": "<Fallback>", "false": "<ReactiveFallback>"},
    ("Parallel", "policy"): {"success_on_one": '<Parallel success_count="1" failure_count="1">',
                             "success_on_all": '<Parallel success_count="-1" failure_count="1">'},
    ("Repeat", "num_success"): {None: '<Repeat num_cycles="N">'},
    ("Retry", None): {None: '<RetryUntilSuccessful num_attempts="N"> (for num_failures="N")'},
    ("FailureIsSuccess", None): {None: "<ForceSuccess>"},
    ("SuccessIsFailure", None): {None: "<ForceFailure>"},
    ("SuccessIsRunning", None): {None: "<KeepRunningUntilFailure>"},
}


def _dialect(el: ET.Element) -> str | None:
    """What BT.CPP v4 writes for an element in py_trees' dialect, or None."""
    for (tag, attr), forms in PY_TREES_DIALECT.items():
        if el.tag == tag and (attr is None or attr in el.attrib):
            value = el.get(attr or "memory", "").lower()
            what = f'attribute {attr}="{el.get(attr)}"' if attr else "the node"
            instead = forms.get(value) or forms.get(None) or " or ".join(forms.values())
            return f"{what} is py_trees' dialect, not BehaviorTree.CPP v4's; write {instead}"
    return None


def _parse(path: Path) -> tuple[ET.Element, dict[int, int]]:
    """The document and the line of each element (by ``id``), read with expat."""
    parser = expat.ParserCreate()
    stack: list[ET.Element] = []
    top: list[ET.Element] = []
    lines: dict[int, int] = {}

    def start(tag, attrs):
        el = ET.Element(tag, attrs)
        lines[id(el)] = parser.CurrentLineNumber
        (stack[-1].append(el) if stack else top.append(el))
        stack.append(el)

    parser.StartElementHandler = start
    parser.EndElementHandler = lambda tag: stack.pop()
    try:
        with open(path, "rb") as f:
            parser.ParseFile(f)
    except expat.ExpatError as exc:
        raise TreeFileError(f"tree file {path} is not well-formed XML: {exc}") from None
    return top[0], lines


class _Reader:
    """One file's trees, built with every element checked and named as it goes."""

    def __init__(self, path: Path, leaves: dict[str, type]):
        self.path, self.leaves = path, leaves
        self.root, self.lines = _parse(path)
        if self.root.tag != "root":
            raise TreeFileError(f"tree file {path}: the document element is <{self.root.tag}>; a BehaviorTree.CPP "
                                'file is <root BTCPP_format="4"> holding <BehaviorTree ID="..."> elements')
        fmt = self.root.get("BTCPP_format")
        if fmt != "4":
            raise TreeFileError(f"tree file {path}: <root BTCPP_format={fmt!r}>; allowed: \"4\" "
                                "(BehaviorTree.CPP v4's format)")
        self.trees = {bt.get("ID"): bt for bt in self.root.findall("BehaviorTree")}
        self._name_unnamed()

    def _name_unnamed(self) -> None:
        used: dict[str, int] = {}

        def visit(el):
            if el.tag not in STRUCTURE and el.tag != "SubTree" and "name" not in el.attrib:
                used[el.tag] = used.get(el.tag, 0) + 1
                el.set("name", el.tag if used[el.tag] == 1 else f"{el.tag}{used[el.tag]}")
            for child in el:
                visit(child)

        for bt in self.trees.values():
            for child in bt:
                visit(child)

    def where(self, el: ET.Element, trail: str) -> str:
        return f"{self.path}:{self.lines.get(id(el), '?')}: <{el.tag}> at {trail}"

    def build(self, tree_id: str | None) -> py_trees.behaviour.Behaviour:
        main = tree_id or self.root.get("main_tree_to_execute") or (next(iter(self.trees)) if len(self.trees) == 1 else None)
        if main not in self.trees:
            raise TreeFileError(f"tree file {self.path}: no BehaviorTree with ID {main!r}; it has: "
                                f"{', '.join(map(str, self.trees)) or 'none'} (choose with main_tree_to_execute "
                                "or the stage's tree_id)")
        return self._tree(main, (), str(main))

    def _tree(self, tree_id: str, active: tuple, trail: str):
        bt = self.trees[tree_id]
        kids = list(bt)
        if len(kids) != 1:
            raise TreeFileError(f"{self.where(bt, trail)}: a BehaviorTree holds exactly one node, this one {len(kids)}")
        return self._node(kids[0], (*active, tree_id), trail)

    def _node(self, el: ET.Element, active: tuple, trail: str):
        tag = el.tag
        here = f"{trail}/{el.get('name', tag)}"
        if tag == "SubTree":
            target = el.get("ID")
            if target not in self.trees:
                raise TreeFileError(f"{self.where(el, here)}: no BehaviorTree with ID {target!r}; it has: "
                                    f"{', '.join(map(str, self.trees))}{did_you_mean(str(target), self.trees)}")
            if target in active:
                raise TreeFileError(f"{self.where(el, here)}: SubTree {target!r} includes itself")
            return self._tree(target, active, f"{here}[{target}]")
        for key, value in el.attrib.items():
            if "{" in value:
                raise TreeFileError(f"{self.where(el, here)}: attribute {key}={value!r}: the leaves exchange data "
                                    "on the trial's blackboard, not through port remappings")
        old = None if tag in self.leaves else _dialect(el)
        if old:
            raise TreeFileError(f"{self.where(el, here)}: {old}")
        if tag in self.leaves:
            if len(el):
                raise TreeFileError(f"{self.where(el, here)}: a leaf has no children")
            return self._leaf(el, here, self.leaves[tag])
        if tag not in CONTROLS:
            known = sorted(self.leaves) + sorted(CONTROLS) + ["SubTree"]
            raise TreeFileError(f"{self.where(el, here)} is not a known node{did_you_mean(tag, known)}; allowed: "
                                f"{', '.join(known)}")
        spec = CONTROLS[tag]
        values = self._ports(el, here, spec.ports, spec.required)
        kids = [self._node(child, active, here) for child in el]
        wanted = {"one": 1, "none": 0}.get(spec.children)
        if wanted is not None and len(kids) != wanted or spec.children == "many" and not kids:
            need = {"one": "exactly one child", "none": "no children", "many": "one child or more"}[spec.children]
            raise TreeFileError(f"{self.where(el, here)}: {tag} takes {need}, this one has {len(kids)}")
        return spec.build(el.get("name"), kids, values)

    def _ports(self, el: ET.Element, here: str, ports: dict[str, Port], required=()) -> dict:
        given = {k: v for k, v in el.attrib.items() if k != "name"}
        unknown = sorted(set(given) - set(ports))
        if unknown:
            raise TreeFileError(f"{self.where(el, here)}: unknown attribute(s) {', '.join(unknown)}"
                                f"{did_you_mean(unknown[0], ports)}; allowed: "
                                f"{', '.join(sorted(ports)) or 'none (only name)'}")
        missing = [k for k in required if k not in given]
        if missing:
            raise TreeFileError(f"{self.where(el, here)}: attribute {missing[0]} is required "
                                f"({ports[missing[0]].doc}; {ports[missing[0]].allowed()})")
        out = {}
        for key, spec in ports.items():
            try:
                out[key] = spec.parse(f"attribute {key}", given[key]) if key in given else spec.default
            except PortError as exc:
                raise TreeFileError(f"{self.where(el, here)}: {exc}") from None
        return out

    def _leaf(self, el: ET.Element, here: str, cls: type):
        values = self._ports(el, here, cls.ports_of())
        try:
            return cls(name=el.get("name"), **{k: v for k, v in values.items() if k in el.attrib})
        except (ValueError, TypeError) as exc:
            raise TreeFileError(f"{self.where(el, here)}: {exc}") from None


def load_tree(path: str | Path, leaves: dict[str, type], tree_id: str | None = None) -> py_trees.behaviour.Behaviour:
    """Build the tree ``tree_id`` (default: the file's ``main_tree_to_execute``) of the BT.CPP v4
    file ``path`` from the registered ``leaves`` ({tag: leaf class}); a :class:`TreeFileError`
    names whatever is wrong (file, line, node path, attribute, what is allowed)."""
    path = Path(path)
    if not path.is_file():
        raise TreeFileError(f"tree file {path} does not exist")
    return _Reader(path, leaves).build(tree_id)


def _xml_value(v) -> str:
    return str(v).lower() if isinstance(v, bool) else str(v)


def _control_element(node) -> tuple[str, dict]:
    """The BT.CPP tag and attributes of a py_trees control node, or a TreeFileError."""
    if isinstance(node, control.SequenceWithMemory):
        return "SequenceWithMemory", {}
    if isinstance(node, py_trees.composites.Sequence):
        return ("Sequence" if node.memory else "ReactiveSequence"), {}
    if isinstance(node, py_trees.composites.Selector):
        return ("Fallback" if node.memory else "ReactiveFallback"), {}
    if isinstance(node, control.Parallel):
        return "Parallel", {"success_count": str(node.success_count), "failure_count": str(node.failure_count)}
    if isinstance(node, py_trees.composites.Parallel):
        policy = node.policy
        if isinstance(policy, py_trees.common.ParallelPolicy.SuccessOnOne):
            return "Parallel", {"success_count": "1", "failure_count": "1"}
        if isinstance(policy, py_trees.common.ParallelPolicy.SuccessOnAll):
            return "Parallel", {"success_count": "-1", "failure_count": "1"}
        raise TreeFileError(f"{node.name}: parallel policy {type(policy).__name__} has no BehaviorTree.CPP form; "
                            "allowed: SuccessOnOne, SuccessOnAll (or actions.control.Parallel)")
    exact = {dec.Inverter: "Inverter", dec.FailureIsSuccess: "ForceSuccess", dec.SuccessIsFailure: "ForceFailure",
             dec.SuccessIsRunning: "KeepRunningUntilFailure", py_trees.behaviours.Success: "AlwaysSuccess",
             py_trees.behaviours.Failure: "AlwaysFailure"}
    if type(node) in exact:
        return exact[type(node)], {}
    if type(node) is dec.Repeat:
        return "Repeat", {"num_cycles": str(node.num_success)}
    if type(node) is dec.Retry:
        return "RetryUntilSuccessful", {"num_attempts": str(node.num_failures)}
    raise TreeFileError(f"{node.name}: a {type(node).__module__}.{type(node).__name__} has no BehaviorTree.CPP "
                        "form (only leaves derived from actions.behaviours.Leaf and the control nodes of "
                        "actions.tree_xml.CONTROLS)")


def tree_to_xml(root: py_trees.behaviour.Behaviour, tree_id: str | None = None) -> str:
    """The tree as a BehaviorTree.CPP v4 file, with a ``<TreeNodesModel>`` declaring each leaf
    and its ports (what Groot2 reads), loadable again by :func:`load_tree`; an error names any
    node that has no BT.CPP form."""
    tree_id = tree_id or root.name
    doc = ET.Element("root", {"BTCPP_format": "4", "main_tree_to_execute": tree_id})
    bt = ET.SubElement(doc, "BehaviorTree", {"ID": tree_id})
    models: dict[str, type] = {}

    def element(node, parent):
        attrs = {"name": node.name}
        if isinstance(node, Leaf):
            tag = type(node).__name__
            models[tag] = type(node)
            attrs.update({k: _xml_value(v) for k, v in node.attributes().items() if v is not None})
        else:
            tag, more = _control_element(node)
            attrs.update(more)
        el = ET.SubElement(parent, tag, attrs)
        for child in node.children:
            element(child, el)

    element(root, bt)
    model = ET.SubElement(doc, "TreeNodesModel")
    for tag in sorted(models):
        model.append(node_model(tag, models[tag]))
    ET.indent(doc)
    return ET.tostring(doc, encoding="unicode") + "\n"


def node_model(tag: str, cls: type) -> ET.Element:
    """A leaf's ``<TreeNodesModel>`` entry: ``<Action ID=...>`` (or ``Condition``) with an
    ``<input_port name= type= default=>description</input_port>`` per port."""
    el = ET.Element(getattr(cls, "kind", "Action"), {"ID": tag})
    for name, port in cls.ports_of().items():
        attrs = {"name": name, "type": port.cpp_type}
        if port.default is not None:
            attrs["default"] = _xml_value(port.default)
        p = ET.SubElement(el, "input_port", attrs)
        p.text = "; ".join(x for x in (port.doc, f"allowed: {port.allowed()}") if x)
    return el


def tree_text(root: py_trees.behaviour.Behaviour) -> str:
    """The tree as py_trees draws it, with each leaf's attributes (to compare two trees)."""
    lines = []
    for node in root.iterate():
        attrs = node.attributes() if isinstance(node, Leaf) else {}
        lines.append(f"{type(node).__name__} {node.name} {sorted(attrs.items())}")
    return "\n".join(lines)

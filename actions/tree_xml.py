"""Trees as files in the BehaviorTree.CPP XML format (the format Groot edits), read by py_trees'
own parser (``py_trees.parsers.behaviour_tree_xml``) and written from any tree built of
registered leaves and py_trees' composites.

Elements: ``Sequence`` and ``Fallback`` (a py_trees Selector), each with ``memory="true|false"``
(false: re-evaluated from the first child every tick, as BT.CPP's reactive ones are);
``Parallel`` with ``policy="success_on_one|success_on_all"``; py_trees' decorators by class name
(``Repeat num_success="12"``, ``Inverter``, ...); ``SubTree ID="..."``; and every registered
leaf (``pps-plugins`` lists them) with its constructor's arguments as attributes::

    <root BTCPP_format="4" main_tree_to_execute="MyReach">
      <BehaviorTree ID="MyReach">
        <Sequence name="MyReach" memory="true">
          <ObserveScene name="ObserveScene"/>
          <SelectTarget name="SelectTarget"/>
          <ChooseFinalNode name="RandomFinalNode" mode="random"/>
          ...
        </Sequence>
      </BehaviorTree>
    </root>

The leaves exchange data through the trial's blackboard (``/trial/``), not through ports, so an
element takes no ``{key}`` remappings.  A node keeps the ``name`` the file gives it (the parser's
dotted parent prefix is taken off again, so a record's ``failed_at`` reads as it does for the
same tree built in Python); a node without a name gets its tag (numbered when repeated), never
the parser's random one, so that records stay deterministic.
"""
from __future__ import annotations

import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import py_trees

from actions.behaviours import Leaf

COMPOSITES = ("Sequence", "Fallback", "Selector", "Parallel")
STRUCTURE = ("root", "BehaviorTree", "SubTree", "Import", "Include", "TreeNodesModel")
PARALLEL_POLICIES = {py_trees.common.ParallelPolicy.SuccessOnOne: "success_on_one",
                     py_trees.common.ParallelPolicy.SuccessOnAll: "success_on_all"}


class TreeFileError(ValueError):
    """An XML tree that cannot be built: names the file, the element and what is allowed."""


#: py_trees' decorators whose constructor arguments an XML attribute can give (the others take a
#: Python callable or a blackboard client; Timeout reads the wall clock, which would make a run's
#: records depend on the machine's speed).
XML_DECORATORS = ("Repeat", "Retry", "Inverter", "PassThrough", "FailureIsRunning",
                  "FailureIsSuccess", "RunningIsFailure", "RunningIsSuccess", "SuccessIsFailure",
                  "SuccessIsRunning")


def _decorators() -> dict[str, type]:
    return {name: getattr(py_trees.decorators, name) for name in XML_DECORATORS}


def _where(path, elem: ET.Element, trail: str) -> str:
    return f"{path}: <{elem.tag}> at {trail}"


def check_tree_file(path: str | Path, leaves: dict[str, type], tree_id: str | None = None) -> ET.ElementTree:
    """Parse ``path`` and check every element against what can be built (before any trial runs);
    returns the document with every unnamed node named deterministically."""
    path = Path(path)
    if not path.is_file():
        raise TreeFileError(f"tree file {path} does not exist")
    try:
        doc = ET.parse(path)
    except ET.ParseError as exc:
        raise TreeFileError(f"tree file {path} is not well-formed XML: {exc}") from None
    root = doc.getroot()
    trees = {bt.get("ID"): bt for bt in root.iter("BehaviorTree")}
    main = tree_id or root.get("main_tree_to_execute") or (next(iter(trees)) if len(trees) == 1 else None)
    if main not in trees:
        raise TreeFileError(f"tree file {path}: no BehaviorTree with ID {main!r}; it has: "
                            f"{', '.join(map(str, trees)) or 'none'} (choose with main_tree_to_execute "
                            "or the stage's tree_id)")
    root.set("main_tree_to_execute", main)
    allowed = sorted(leaves) + list(COMPOSITES) + sorted(_decorators()) + ["SubTree"]
    used: dict[str, int] = {}

    def visit(elem: ET.Element, trail: str) -> None:
        tag = elem.tag
        here = f"{trail}/{elem.get('name', tag)}"
        if tag == "SubTree" and elem.get("ID") not in trees:
            raise TreeFileError(f"{_where(path, elem, here)}: no BehaviorTree with ID {elem.get('ID')!r}")
        if tag not in STRUCTURE:
            if tag not in allowed:
                raise TreeFileError(f"{_where(path, elem, here)} is not a known node; allowed: "
                                    f"{', '.join(allowed)}")
            for key, value in elem.attrib.items():
                if "{" in value:
                    raise TreeFileError(f"{_where(path, elem, here)}: attribute {key}={value!r}: the "
                                        "leaves exchange data on the trial's blackboard, not through "
                                        "port remappings")
            if tag in leaves:
                _check_leaf_attributes(path, elem, here, leaves[tag])
            if "name" not in elem.attrib:
                used[tag] = used.get(tag, 0) + 1
                elem.set("name", tag if used[tag] == 1 else f"{tag}{used[tag]}")
        for child in elem:
            visit(child, here)

    for bt in trees.values():
        for child in bt:
            visit(child, bt.get("ID"))
    return doc


def _check_leaf_attributes(path, elem: ET.Element, trail: str, cls: type) -> None:
    import inspect

    params = {k for k, v in inspect.signature(cls.__init__).parameters.items()
              if k not in ("self", "name") and v.kind is v.POSITIONAL_OR_KEYWORD}
    unknown = set(elem.attrib) - params - {"name"}
    if unknown:
        raise TreeFileError(f"{_where(path, elem, trail)}: unknown attribute(s) {', '.join(sorted(unknown))}; "
                            f"allowed: {', '.join(sorted(params)) or 'none (only name)'}")


def load_tree(path: str | Path, leaves: dict[str, type], tree_id: str | None = None) -> py_trees.behaviour.Behaviour:
    """Build the tree ``tree_id`` (default: the file's ``main_tree_to_execute``) of the XML file
    ``path`` from the registered ``leaves`` ({tag: leaf class})."""
    from py_trees.parsers.behaviour_tree_xml import XMLParserError, parse_behaviour_tree_xml

    doc = check_tree_file(path, leaves, tree_id)
    fd, tmp = tempfile.mkstemp(suffix=".xml", dir=str(Path(path).resolve().parent))
    try:
        with os.fdopen(fd, "wb") as f:
            doc.write(f, encoding="utf-8", xml_declaration=True)
        try:
            tree = parse_behaviour_tree_xml(tmp, node_registry=dict(leaves))
        except (XMLParserError, ValueError, TypeError, NotImplementedError) as exc:
            raise TreeFileError(f"tree file {path}: {exc}") from None
    finally:
        os.unlink(tmp)
    _drop_parent_prefixes(tree)
    return tree


def _drop_parent_prefixes(tree: py_trees.behaviour.Behaviour) -> None:
    """Give every node the name its element has ("Reach.PlanPath" -> "PlanPath") unless that
    would make two nodes' names the same (a subtree used twice keeps the parser's names)."""
    nodes = list(tree.iterate())
    short = [n.name.rsplit(".", 1)[-1] for n in nodes]
    for node, name in zip(nodes, short):
        if short.count(name) == 1:
            node.name = name


def tree_to_xml(root: py_trees.behaviour.Behaviour, tree_id: str | None = None) -> str:
    """The tree in the BehaviorTree.CPP format, loadable again by :func:`load_tree`; an error
    names any node that has no XML form (a behaviour that is not a registered-style leaf)."""
    tree_id = tree_id or root.name
    doc = ET.Element("root", {"BTCPP_format": "4", "main_tree_to_execute": tree_id})
    bt = ET.SubElement(doc, "BehaviorTree", {"ID": tree_id})
    decorators = _decorators()

    def element(node, parent):
        attrs = {"name": node.name}
        if isinstance(node, Leaf):
            for k, v in node.attributes().items():
                if v is not None:
                    attrs[k] = str(v).lower() if isinstance(v, bool) else str(v)
            tag = type(node).__name__
        elif isinstance(node, py_trees.composites.Sequence):
            tag, attrs["memory"] = "Sequence", str(node.memory).lower()
        elif isinstance(node, py_trees.composites.Selector):
            tag, attrs["memory"] = "Fallback", str(node.memory).lower()
        elif isinstance(node, py_trees.composites.Parallel):
            policy = PARALLEL_POLICIES.get(type(node.policy))
            if policy is None:
                raise TreeFileError(f"{node.name}: parallel policy {type(node.policy).__name__} has no "
                                    f"XML form; allowed: {', '.join(PARALLEL_POLICIES.values())}")
            tag, attrs["policy"] = "Parallel", policy
        elif type(node).__name__ in decorators and isinstance(node, py_trees.decorators.Decorator):
            tag = type(node).__name__
            if isinstance(node, py_trees.decorators.Repeat):
                attrs["num_success"] = str(node.num_success)
            elif isinstance(node, py_trees.decorators.Retry):
                attrs["num_failures"] = str(node.num_failures)
        else:
            raise TreeFileError(f"{node.name}: a {type(node).__module__}.{type(node).__name__} has no "
                                "XML form (only leaves derived from actions.behaviours.Leaf, "
                                "py_trees' composites and its decorators)")
        el = ET.SubElement(parent, tag, attrs)
        for child in node.children:
            element(child, el)

    element(root, bt)
    ET.indent(doc)
    return ET.tostring(doc, encoding="unicode") + "\n"


def tree_text(root: py_trees.behaviour.Behaviour) -> str:
    """The tree as py_trees draws it, with each leaf's attributes (to compare two trees)."""
    lines = []
    for node in root.iterate():
        attrs = node.attributes() if isinstance(node, Leaf) else {}
        lines.append(f"{type(node).__name__} {node.name} {sorted(attrs.items())}")
    return "\n".join(lines)

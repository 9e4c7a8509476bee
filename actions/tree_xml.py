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
``SequenceWithMemory``                                 :class:`ppsframework.actions.control.SequenceWithMemory`
``Fallback``                                           ``Selector(memory=True)``
``ReactiveFallback``                                   ``Selector(memory=False)``
``Parallel success_count= failure_count=``             :class:`ppsframework.actions.control.Parallel` (written from
                                                       py_trees' ``Parallel``: SuccessOnOne is 1 / 1,
                                                       SuccessOnAll -1 / 1)
``Inverter``                                           ``decorators.Inverter``
``ForceSuccess``, ``ForceFailure``                     ``FailureIsSuccess``, ``SuccessIsFailure``
``RetryUntilSuccessful num_attempts=``                 ``Retry(num_failures=num_attempts)``
``Repeat num_cycles=``                                 ``Repeat(num_success=num_cycles)`` (0: ``Success``)
``KeepRunningUntilFailure``                            ``SuccessIsRunning``
``AlwaysSuccess``, ``AlwaysFailure``                   ``behaviours.Success``, ``behaviours.Failure``
``SubTree ID=``                                        the tree of that ID, in place
=====================================================  ===============================================

Every other element is a registered leaf (``pps-plugins`` lists them), its attributes other than
``name`` its input ports (:class:`ppsframework.actions.behaviours.Port`): checked by type, range and choice
when the file is read, before any trial, and an error names the file, line, node path,
attribute and what is allowed, with the nearest known name for a misspelt one.

A file is a skill with arguments, as BT.CPP's own files are: the ``<TreeNodesModel>`` declares a
tree's arguments as a ``<SubTree ID=...>`` entry with its ``input_port`` elements, a port value
``{key}`` is the argument ``key`` (BT.CPP reads it from the tree's blackboard), a ``SubTree``
passes arguments on (``_autoremap="true"``, or ``key="{other}"`` / ``key="value"``), and
``_skipIf="script"`` leaves a node out (``!preshape``, ``approach != 'cosine'``, ``a && b``).
The arguments are fixed for a tree's life, so both are settled when the tree is built: a skipped
node is not built at all, as BT.CPP would skip it at every tick.  ``<include path=...>`` reads
another file's trees (relative to the including file).  The leaves exchange what they learn in a
trial on its blackboard (``/trial/``), not through port remappings.  A node keeps the ``name``
the file gives it; one without gets its tag (numbered when repeated), so that records stay
deterministic.  Files in py_trees' own dialect (``Sequence memory=``, ``Parallel policy=``,
``Repeat num_success=``, ...) are refused naming the BT.CPP form.
"""
from __future__ import annotations

import operator
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable
from xml.parsers import expat

import py_trees
from py_trees import decorators as dec

from ppsframework.actions import control
from ppsframework.actions.behaviours import Leaf, Port, PortError, did_you_mean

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
    "Repeat": Control(lambda name, kids, a: dec.Repeat(name, kids[0], a["num_cycles"]) if a["num_cycles"]
                      else py_trees.behaviours.Success(name),  # BT.CPP: 0 cycles succeed at once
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


#: The types a ``<TreeNodesModel>`` port may declare, as Python types.
_MODEL_TYPES = {"bool": bool, "int": int, "double": float, "std::string": str}

#: BT.CPP v4's pre- and post-condition attributes; only ``_skipIf`` is read, the others refused.
_CONDITIONS = ("_skipIf", "_successIf", "_failureIf", "_while", "_onSuccess", "_onFailure", "_onHalted", "_post")


_COMPARISONS = {"==": operator.eq, "!=": operator.ne, "<": operator.lt, ">": operator.gt,
                "<=": operator.le, ">=": operator.ge}


def _tokens(text: str) -> list[str]:
    out, i = [], 0
    while i < len(text):
        c = text[i]
        if c.isspace():
            i += 1
        elif text[i:i + 2] in ("==", "!=", "&&", "||", "<=", ">="):
            out.append(text[i:i + 2])
            i += 2
        elif c in "!()<>":
            out.append(c)
            i += 1
        elif c == "'":
            j = text.find("'", i + 1)
            if j < 0:
                raise ValueError("a string is not closed")
            out.append(text[i:j + 1])
            i = j + 1
        elif c.isalnum() or c in "_.-":
            j = i
            while j < len(text) and (text[j].isalnum() or text[j] in "_.-"):
                j += 1
            out.append(text[i:j])
            i = j
        else:
            raise ValueError(f"{c!r} is not part of the scripts read here")
    return out


def evaluate_script(text: str, scope: dict):
    """A BT.CPP script expression of the kind ``_skipIf`` holds, over the tree's arguments:
    names, 'strings', numbers, true / false, ``!``, ``== != < > <= >=``, ``&&``, ``||`` and
    parentheses.  A ValueError says what is wrong."""
    toks = _tokens(text)
    pos = [0]

    def peek():
        return toks[pos[0]] if pos[0] < len(toks) else None

    def take():
        pos[0] += 1
        return toks[pos[0] - 1]

    def atom():
        t = take() if peek() is not None else None
        if t is None:
            raise ValueError("it ends too soon")
        if t == "(":
            v = either()
            if take() != ")":
                raise ValueError("a '(' is not closed")
            return v
        if t == "!":
            return not atom()
        if t.startswith("'"):
            return t[1:-1]
        if t in ("true", "false"):
            return t == "true"
        try:
            return float(t) if any(c in t for c in ".e") else int(t)
        except ValueError:
            pass
        if t not in scope:
            raise ValueError(f"{t!r} is not an argument of this tree{did_you_mean(t, scope)}; it has: "
                             f"{', '.join(sorted(scope)) or 'none'}")
        return scope[t]

    def compare():
        v = atom()
        while peek() in _COMPARISONS:
            v = _COMPARISONS[take()](v, atom())
        return v

    def joined(op: str, operand, combine):
        """``operand (op operand)*``, combined as booleans (one operand alone keeps its value)."""
        v = operand()
        while peek() == op:
            take()
            v = combine(bool(v), bool(operand()))
        return v

    def both():
        return joined("&&", compare, lambda a, b: a and b)

    def either():
        return joined("||", both, lambda a, b: a or b)

    value = either()
    if peek() is not None:
        raise ValueError(f"{peek()!r} is not expected there")
    return value


#: The files read so far, each as its reader left it (trees, arguments, element lines), with the
#: stamp of every file it read: a tree is built once per trial, its file parsed once per process
#: while no file of it changes.  Building reads the parsed elements and never changes them.
_DOCUMENTS: dict[Path, tuple[dict, tuple]] = {}


def _stamp(path: Path) -> tuple | None:
    """What tells a file changed: its modification time and size (None: it is gone)."""
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size


class _Reader:
    """One file's trees (and its includes'), built with every element checked and named as it goes."""

    def __init__(self, path: Path, leaves: dict[str, type]):
        self.path, self.leaves = path, leaves
        key = path.resolve()
        cached = _DOCUMENTS.get(key)
        if cached is not None and all(_stamp(f) == stamp for f, stamp in cached[0].items()):
            self.lines, self.trees, self.arguments, self.root = cached[1]
            return
        self.lines: dict[int, tuple[Path, int]] = {}
        self.trees: dict[str, ET.Element] = {}
        self.arguments: dict[str, dict[str, Port]] = {}
        stamps: dict[Path, tuple | None] = {}
        self.root = self._read(path, stamps)
        _DOCUMENTS[key] = (stamps, (self.lines, self.trees, self.arguments, self.root))

    def _read(self, path: Path, seen: dict) -> ET.Element:
        """Read ``path`` and what it includes (``seen``: each file read, with its stamp); returns
        its document element."""
        seen[path.resolve()] = _stamp(path)
        root, lines = _parse(path)
        self.lines.update({k: (path, v) for k, v in lines.items()})
        if root.tag != "root":
            raise TreeFileError(f"tree file {path}: the document element is <{root.tag}>; a BehaviorTree.CPP "
                                'file is <root BTCPP_format="4"> holding <BehaviorTree ID="..."> elements')
        fmt = root.get("BTCPP_format")
        if fmt != "4":
            raise TreeFileError(f"tree file {path}: <root BTCPP_format={fmt!r}>; allowed: \"4\" "
                                "(BehaviorTree.CPP v4's format)")
        for bt in root.findall("BehaviorTree"):
            if bt.get("ID") in self.trees:
                raise TreeFileError(f"{self.where(bt, str(bt.get('ID')))}: a second BehaviorTree with ID "
                                    f"{bt.get('ID')!r} (IDs are unique across a file and its includes)")
            self.trees[bt.get("ID")] = bt
        self._name_unnamed(root)
        for entry in root.findall("TreeNodesModel/SubTree"):
            self.arguments[entry.get("ID")] = {p.get("name"): self._argument(entry, p)
                                              for p in entry.findall("input_port")}
        for inc in root.findall("include"):
            target = (path.parent / inc.get("path", "")).resolve()
            if not inc.get("path") or not target.is_file():
                raise TreeFileError(f"{self.where(inc, 'include')}: path={inc.get('path')!r}: no such file "
                                    f"(relative to {path.parent})")
            if target not in seen:
                self._read(target, seen)
        return root

    def _argument(self, entry: ET.Element, port: ET.Element) -> Port:
        """A tree's argument as its ``<TreeNodesModel>`` declares it."""
        kind = port.get("type", "std::string")
        if kind not in _MODEL_TYPES:
            raise TreeFileError(f"{self.where(port, str(entry.get('ID')))}: argument {port.get('name')!r} has "
                                f"type {kind!r}; allowed: {', '.join(_MODEL_TYPES)}")
        spec = Port(_MODEL_TYPES[kind], None, (port.text or "").strip(), optional=True)
        if port.get("default") is None:
            return spec
        try:
            default = spec.parse(f"argument {port.get('name')}'s default", port.get("default"))
        except PortError as exc:
            raise TreeFileError(f"{self.where(port, str(entry.get('ID')))}: {exc}") from None
        return Port(spec.type, default, spec.doc)

    def _name_unnamed(self, root: ET.Element) -> None:
        used: dict[str, int] = {}

        def visit(el):
            if el.tag not in STRUCTURE and el.tag != "SubTree" and "name" not in el.attrib:
                used[el.tag] = used.get(el.tag, 0) + 1
                el.set("name", el.tag if used[el.tag] == 1 else f"{el.tag}{used[el.tag]}")
            for child in el:
                visit(child)

        for bt in root.findall("BehaviorTree"):
            for child in bt:
                visit(child)

    def where(self, el: ET.Element, trail: str) -> str:
        path, line = self.lines.get(id(el), (self.path, "?"))
        return f"{path}:{line}: <{el.tag}> at {trail}"

    def build(self, tree_id: str | None, arguments: dict | None = None) -> py_trees.behaviour.Behaviour:
        main = tree_id or self.root.get("main_tree_to_execute") or \
            (next(iter(self.trees)) if len(self.trees) == 1 else None)
        if main not in self.trees:
            raise TreeFileError(f"tree file {self.path}: no BehaviorTree with ID {main!r}; it has: "
                                f"{', '.join(map(str, self.trees)) or 'none'} (choose with main_tree_to_execute "
                                "or the stage's tree_id)")
        declared = self.arguments.get(main, {})
        unknown = sorted(set(arguments or {}) - set(declared))
        if unknown:
            raise TreeFileError(f"tree file {self.path}: {main} takes no argument {unknown[0]!r}"
                                f"{did_you_mean(unknown[0], declared)}; its arguments (<TreeNodesModel><SubTree "
                                f"ID=\"{main}\">): {', '.join(sorted(declared)) or 'none'}")
        scope = {}
        for key, spec in declared.items():
            try:
                scope[key] = spec.check(f"{main}'s argument {key}", (arguments or {}).get(key, spec.default))
            except PortError as exc:
                raise TreeFileError(f"tree file {self.path}: {exc}") from None
        return self._tree(main, scope, (), str(main))

    def _tree(self, tree_id: str, scope: dict, active: tuple, trail: str):
        bt = self.trees[tree_id]
        kids = list(bt)
        if len(kids) != 1:
            raise TreeFileError(f"{self.where(bt, trail)}: a BehaviorTree holds exactly one node, this one {len(kids)}")
        node = self._node(kids[0], scope, (*active, tree_id), trail)
        if node is None:
            raise TreeFileError(f"{self.where(kids[0], trail)}: the whole tree is skipped (_skipIf)")
        return node

    def _skipped(self, el: ET.Element, here: str, scope: dict) -> bool:
        for key in el.attrib:
            if key.startswith("_") and key not in ("_skipIf", "_autoremap"):
                allowed = "_skipIf" + (", _autoremap" if el.tag == "SubTree" else "")
                raise TreeFileError(f"{self.where(el, here)}: attribute {key}: not read here; allowed: {allowed} "
                                    "(settled once from the tree's arguments)")
        if "_skipIf" not in el.attrib:
            return False
        try:
            return bool(evaluate_script(el.get("_skipIf"), scope))
        except ValueError as exc:
            raise TreeFileError(f"{self.where(el, here)}: _skipIf={el.get('_skipIf')!r}: {exc}") from None

    def _resolved(self, el: ET.Element, here: str, scope: dict, skip=("name",)) -> dict:
        """The element's attributes: text as written, or ``{key}`` as the argument's value."""
        out = {}
        for key, value in el.attrib.items():
            if key in skip or key.startswith("_"):
                continue
            if value.startswith("{") and value.endswith("}") and value.count("{") == 1:
                ref = value[1:-1]
                if ref not in scope:
                    raise TreeFileError(f"{self.where(el, here)}: attribute {key}={value!r}: {ref!r} is not an "
                                        f"argument of this tree{did_you_mean(ref, scope)}; it has: "
                                        f"{', '.join(sorted(scope)) or 'none'}")
                out[key] = _Value(scope[ref])
            elif "{" in value:
                raise TreeFileError(f"{self.where(el, here)}: attribute {key}={value!r}: a port is a value or "
                                    "one argument {key}, nothing between")
            else:
                out[key] = value
        return out

    def _node(self, el: ET.Element, scope: dict, active: tuple, trail: str):
        """The py_trees node of ``el``, or None when ``_skipIf`` leaves it out."""
        tag = el.tag
        here = f"{trail}/{el.get('name', tag)}"
        if self._skipped(el, here, scope):
            return None
        if tag == "SubTree":
            return self._subtree(el, here, scope, active)
        old = None if tag in self.leaves else _dialect(el)
        if old:
            raise TreeFileError(f"{self.where(el, here)}: {old}")
        if tag in self.leaves:
            if len(el):
                raise TreeFileError(f"{self.where(el, here)}: a leaf has no children")
            return self._leaf(el, here, self.leaves[tag], scope)
        if tag not in CONTROLS:
            known = sorted(self.leaves) + sorted(CONTROLS) + ["SubTree"]
            raise TreeFileError(f"{self.where(el, here)} is not a known node{did_you_mean(tag, known)}; allowed: "
                                f"{', '.join(known)}")
        spec = CONTROLS[tag]
        values = self._ports(el, here, spec.ports, self._resolved(el, here, scope), spec.required)
        kids = [k for k in (self._node(child, scope, active, here) for child in el) if k is not None]
        wanted = {"one": 1, "none": 0}.get(spec.children)
        if wanted is not None and len(kids) != wanted or spec.children == "many" and not kids:
            need = {"one": "exactly one child", "none": "no children", "many": "one child or more"}[spec.children]
            raise TreeFileError(f"{self.where(el, here)}: {tag} takes {need}, this one has {len(kids)}"
                                + (" (after _skipIf)" if len(kids) != len(el) else ""))
        return spec.build(el.get("name"), kids, values)

    def _subtree(self, el: ET.Element, here: str, scope: dict, active: tuple):
        target = el.get("ID")
        if target not in self.trees:
            raise TreeFileError(f"{self.where(el, here)}: no BehaviorTree with ID {target!r}; it has: "
                                f"{', '.join(map(str, self.trees))}{did_you_mean(str(target), self.trees)}")
        if target in active:
            raise TreeFileError(f"{self.where(el, here)}: SubTree {target!r} includes itself")
        declared = self.arguments.get(target, {})
        remap = el.get("_autoremap", "false").lower()
        if remap not in ("true", "false"):
            raise TreeFileError(f"{self.where(el, here)}: attribute _autoremap = {remap!r}; allowed: true, false")
        inner = dict(scope) if remap == "true" else {}
        given = self._resolved(el, here, scope, skip=("name", "ID"))
        for key, spec in declared.items():
            if key in given:
                value = given[key]
                try:
                    inner[key] = spec.check(f"attribute {key}", value.value) if isinstance(value, _Value) \
                        else spec.parse(f"attribute {key}", value)
                except PortError as exc:
                    raise TreeFileError(f"{self.where(el, here)}: {exc}") from None
            elif key not in inner:
                if spec.default is None and not spec.optional:
                    raise TreeFileError(f"{self.where(el, here)}: SubTree {target} needs its argument {key} "
                                        f"({spec.doc}); pass it, or _autoremap=\"true\"")
                inner[key] = spec.default
        for key, value in given.items():
            if key not in declared:
                inner[key] = value.value if isinstance(value, _Value) else value
        return self._tree(target, inner, active, f"{here}[{target}]")

    def _ports(self, el: ET.Element, here: str, ports: dict[str, Port], given: dict, required=()) -> dict:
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
                if key not in given:
                    out[key] = spec.default
                elif isinstance(given[key], _Value):
                    out[key] = spec.check(f"attribute {key}", given[key].value)
                else:
                    out[key] = spec.parse(f"attribute {key}", given[key])
            except PortError as exc:
                raise TreeFileError(f"{self.where(el, here)}: {exc}") from None
        return out

    def _leaf(self, el: ET.Element, here: str, cls: type, scope: dict):
        given = self._resolved(el, here, scope)
        values = self._ports(el, here, cls.ports_of(), given)
        # an argument that is None (left out) leaves the port at its default
        chosen = {k: v for k, v in values.items()
                  if k in given and not (isinstance(given[k], _Value) and given[k].value is None)}
        try:
            return cls(name=el.get("name"), **chosen)
        except (ValueError, TypeError) as exc:
            raise TreeFileError(f"{self.where(el, here)}: {exc}") from None


@dataclass(frozen=True)
class _Value:
    """An attribute given as ``{key}``: the argument's value, already typed."""

    value: object


def load_tree(path: str | Path, leaves: dict[str, type], tree_id: str | None = None,
              arguments: dict | None = None) -> py_trees.behaviour.Behaviour:
    """Build the tree ``tree_id`` (default: the file's ``main_tree_to_execute``) of the BT.CPP v4
    file ``path`` from the registered ``leaves`` ({tag: leaf class}), with ``arguments`` for the
    ones its ``<TreeNodesModel>`` declares; a :class:`TreeFileError` names whatever is wrong (file,
    line, node path, attribute, what is allowed)."""
    path = Path(path)
    if not path.is_file():
        raise TreeFileError(f"tree file {path} does not exist")
    return _Reader(path, leaves).build(tree_id, arguments)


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
                            "allowed: SuccessOnOne, SuccessOnAll (or ppsframework.actions.control.Parallel)")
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
                        "form (only leaves derived from ppsframework.actions.behaviours.Leaf and the control nodes of "
                        "ppsframework.actions.tree_xml.CONTROLS)")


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


def with_leaf_models(path: str | Path, leaves: dict[str, type]) -> str:
    """The text of the tree file ``path`` with its ``<TreeNodesModel>`` holding an entry for each
    leaf its trees use, made from the leaf's ports (its ``<SubTree>`` entries, the trees'
    arguments, kept as written): what Groot2 needs to show and edit the file.
    ``python -m ppsframework.actions.tree_xml FILE...`` writes them in place."""
    doc = ET.parse(path, parser=ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))).getroot()
    model = doc.find("TreeNodesModel")
    if model is None:
        model = ET.SubElement(doc, "TreeNodesModel")
    for entry in [e for e in model if e.tag != "SubTree"]:
        model.remove(entry)
    used = sorted({el.tag for bt in doc.findall("BehaviorTree") for el in bt.iter() if el.tag in leaves})
    for tag in used:
        model.append(node_model(tag, leaves[tag]))
    ET.indent(doc)
    return ET.tostring(doc, encoding="unicode") + "\n"


if __name__ == "__main__":
    import sys

    from ppsframework.actions.behaviours import leaf_classes

    for name in sys.argv[1:]:
        Path(name).write_text(with_leaf_models(name, leaf_classes()))
        print(f"wrote the leaf models of {name}")

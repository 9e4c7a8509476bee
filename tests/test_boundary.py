"""The senses boundary and the import direction, checked on the source."""
from __future__ import annotations

import ast

from tests.conftest import ROOT


def _imports(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module


def _files(pkg):
    return sorted((ROOT / pkg).rglob("*.py"))


#: The checkout's folders and the modules they are inside the one import package.
PACKAGES = {"ppsframework": "ppsframework", "actions": "ppsframework.actions", "plugins": "ppsframework.plugins"}


def _module_name(f) -> str:
    folder, *rest = f.relative_to(ROOT).with_suffix("").parts
    return ".".join([PACKAGES[folder], *rest]).removesuffix(".__init__")


def test_core_and_actions_never_import_a_simulator():
    offenders = [(str(f.relative_to(ROOT)), m) for pkg in ("ppsframework", "actions")
                 for f in _files(pkg) for m in _imports(f) if m.split(".")[0] == "sapien"]
    assert offenders == []


def test_only_bodies_import_the_simulator():
    offenders = [(str(f.relative_to(ROOT)), m) for f in _files("plugins")
                 for m in _imports(f) if m.split(".")[0] == "sapien"
                 and "bodies" not in f.relative_to(ROOT).parts]
    assert offenders == []


def test_core_never_imports_plugins_or_actions():
    offenders = [(str(f.relative_to(ROOT)), m) for f in _files("ppsframework")
                 for m in _imports(f) if m.startswith(("ppsframework.plugins", "ppsframework.actions"))]
    assert offenders == []


def test_everything_imports_the_one_package_by_its_name():
    """actions/ and plugins/ are ppsframework.actions and ppsframework.plugins: a module imported
    as the checkout's top-level ``actions`` too would be loaded twice, its classes two classes."""
    sources = [f for pkg in (*PACKAGES, "tests", "benchmarks", "examples") for f in _files(pkg)]
    offenders = [(str(f.relative_to(ROOT)), m) for f in sources for m in _imports(f)
                 if m.split(".")[0] in ("actions", "plugins")]
    assert len(sources) > 80 and offenders == []


def test_nothing_outside_bodies_names_a_robots_joints():
    names = ("left_s0", "left_w2", "l_gripper", "panda_joint", "panda_finger", "panda_hand")
    offenders = [str(f.relative_to(ROOT)) for pkg in ("ppsframework", "actions", "plugins")
                 for f in _files(pkg) if "bodies" not in f.relative_to(ROOT).parts
                 and any(n in f.read_text() for n in names)]
    assert offenders == []


def _code_strings(f) -> set[str]:
    """The string constants of a module's code (docstrings left out)."""
    tree = ast.parse(f.read_text())
    docs = {id(n.body[0].value) for n in ast.walk(tree)
            if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
            and n.body and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
    return {n.value for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs}


def test_no_stage_tree_feature_or_core_names_a_body_or_a_perception():
    """Stages, trees, features and the core work with whatever body and perception the config
    names: none of them names one of the registered ones in its code."""
    from ppsframework.plugin_manager import build_plugin_manager

    pm = build_plugin_manager()
    names = set(pm.registry("body").names()) | set(pm.registry("perception").names())
    assert {"baxter", "panda", "color", "pointcloud"} <= names
    offenders = [(str(f.relative_to(ROOT)), sorted(_code_strings(f) & names))
                 for pkg in ("ppsframework", "actions", "plugins") for f in _files(pkg)
                 if not {"bodies", "perception"} & set(f.relative_to(ROOT).parts)]
    assert [o for o in offenders if o[1]] == []


def _module_graph():
    """Module -> the modules of ppsframework/, actions/ and plugins/ it imports (at the top or
    inside a function: an import anywhere is an arrow)."""
    modules = {_module_name(f): f for pkg in PACKAGES for f in _files(pkg)}
    graph = {}
    for name, f in modules.items():
        named = set()
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                named |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                named |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
        graph[name] = {m for m in named if m in modules and m != name}
    return graph


def _a_cycle(graph):
    """One import cycle as a list of modules, or None (depth-first search, three colours)."""
    state, stack = {}, []

    def visit(v):
        state[v] = "open"
        stack.append(v)
        for w in sorted(graph[v]):
            if state.get(w) == "open":
                return stack[stack.index(w):] + [w]
            if w not in state and (found := visit(w)):
                return found
        state[v] = "done"
        stack.pop()
        return None

    for v in sorted(graph):
        if v not in state and (found := visit(v)):
            return found
    return None


def test_the_import_graph_has_no_cycle():
    graph = _module_graph()
    assert len(graph) > 40 and "ppsframework.plugins.stages.trials" in graph["ppsframework.plugins.stages.reach"]
    assert _a_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]  # the check sees one
    assert _a_cycle(graph) is None


def test_no_stage_module_imports_another_ones_private_names():
    offenders = []
    for f in _files("plugins"):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("ppsframework.plugins"):
                offenders += [(str(f.relative_to(ROOT)), node.module, a.name) for a in node.names
                              if a.name.startswith("_")]
    assert offenders == []

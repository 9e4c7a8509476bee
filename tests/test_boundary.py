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
                 for m in _imports(f) if m.split(".")[0] in ("plugins", "actions")]
    assert offenders == []


def test_nothing_outside_bodies_names_baxter_joints():
    names = ("left_s0", "left_w2", "l_gripper")
    offenders = [str(f.relative_to(ROOT)) for pkg in ("ppsframework", "actions", "plugins")
                 for f in _files(pkg) if "bodies" not in f.relative_to(ROOT).parts
                 and any(n in f.read_text() for n in names)]
    assert offenders == []

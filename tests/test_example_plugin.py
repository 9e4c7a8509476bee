"""The example third-party plugin package (examples/pps-example-plugin) installed as a user would:
pps-plugins lists it with its distribution, and a tiny curriculum with its stage appended runs,
its feature evaluated by the learning stage and its stage's trials recorded."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT

BIN = Path(sys.executable).parent
PACKAGE = ROOT / "examples" / "pps-example-plugin"


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The package installed (not editable) into a directory of its own, put on PYTHONPATH."""
    tmp = tmp_path_factory.mktemp("example")
    src = tmp / "src"
    shutil.copytree(PACKAGE, src, ignore=shutil.ignore_patterns("__pycache__", "build", "*.egg-info"))
    target = tmp / "site"
    out = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
                          "--target", str(target), str(src)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return {**os.environ, "PYTHONPATH": str(target)}


@pytest.mark.slow
def test_pps_plugins_lists_the_example_with_its_distribution(installed):
    out = subprocess.run([str(BIN / "pps-plugins")], capture_output=True, text=True, env=installed, timeout=120)
    assert out.returncode == 0, out.stderr
    rows = [line for line in out.stdout.splitlines() if "pps-example-plugin 0.1.0" in line]
    assert {line.split()[0] for line in rows} == {"f_depth_gap", "careful_reach", "WaypointBudget"}
    out = subprocess.run([str(BIN / "pps-plugins"), "careful_reach"], capture_output=True, text=True,
                         env=installed, timeout=120)
    assert "stage careful_reach: Reach with the careful tree" in out.stdout
    assert "    selection: str = 'nearest'" in out.stdout


@pytest.mark.slow
def test_the_example_takes_part_in_a_tiny_curriculum(installed, tmp_path):
    stage = ("+curriculum.stages.careful={type: careful_reach, params: {trials: 2, "
             "intersection_from: learn_intersection, selection_from: learn_nearest}}")
    xml = Path(installed["PYTHONPATH"]) / "pps_example_plugin" / "careful_reach.xml"
    from_xml = ("+curriculum.stages.careful_xml={type: trials, params: {skill: tree, tree: '" + str(xml) + "', trials: 2, "
                "learned_from: {bump_detector: observe_bumps, intersection: learn_intersection, "
                "selection: learn_nearest}}}")
    order = ("curriculum.order=[babble,observe_bumps,reach_random,learn_intersection,reach_candidates,"
             "learn_nearest,careful,careful_xml]")  # the tiny curriculum up to what the example needs
    out = subprocess.run([str(BIN / "pps-run"), f"hydra.run.dir={tmp_path}", "curriculum=tiny", stage, from_xml,
                          order], capture_output=True, text=True, env=installed, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    summary = json.loads((tmp_path / "summary.json").read_text())["stages"]
    assert "f_depth_gap" in summary["learn_nearest"]["learned"]["curves"], "the learning stage evaluated it"
    assert summary["careful"]["trials"] == 2 and list(summary)[-1] == "careful_xml"
    records = [json.loads(x) for x in (tmp_path / "records" / "careful.jsonl").read_text().splitlines()]
    assert len(records) == 2 and all("truth" in r and "observed" in r for r in records)
    # the same skill as an XML file, with the package's own leaf in it, runs the same trials
    assert (tmp_path / "records" / "careful_xml.jsonl").read_bytes() == \
        (tmp_path / "records" / "careful.jsonl").read_bytes()
    assert "WaypointBudget" in (tmp_path / "trees" / "careful_xml.txt").read_text()

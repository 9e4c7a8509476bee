"""The console scripts run end to end into a given Hydra run directory."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent


def _run(args, **kw):
    return subprocess.run([str(BIN / args[0]), *args[1:]], capture_output=True, text=True,
                          timeout=300, **kw)


def test_pps_plugins_lists_every_kind_with_distribution():
    out = _run(["pps-plugins"])
    assert out.returncode == 0, out.stderr
    for kind in ("body", "perception", "feature", "stage"):
        assert f"{kind} (" in out.stdout
    assert "baxter" in out.stdout and "color" in out.stdout and "ppsframework 0.1.0" in out.stdout


@pytest.mark.slow
def test_pps_look_writes_pictures_and_numbers(tmp_path):
    out = _run(["pps-look", f"hydra.run.dir={tmp_path}", "seed=3"])
    assert out.returncode == 0, out.stderr
    for f in ("rgb.png", "disparity.png", "overlay.png", "look.json"):
        assert (tmp_path / f).stat().st_size > 0
    info = json.loads((tmp_path / "look.json").read_text())
    assert info["hand"]["palm_px"] > 0 and len(info["objects"]) == 3


def test_pps_look_rejects_unknown_body(tmp_path):
    out = _run(["pps-look", f"hydra.run.dir={tmp_path}", "body.name=nonesuch"])
    assert out.returncode == 2
    assert "unknown body 'nonesuch'; registered body names: baxter" in out.stderr
    assert "Traceback" not in out.stderr


def test_pps_look_names_a_bad_body_parameter_without_a_traceback(tmp_path):
    out = _run(["pps-look", f"hydra.run.dir={tmp_path}", "+body.params.picture_cache=-5"])
    assert out.returncode == 2
    assert "pps-look: body.baxter.params.picture_cache = -5; allowed: >= 0" in out.stderr
    assert "Traceback" not in out.stderr and not (tmp_path / "rgb.png").exists()


def test_pps_report_usage_errors(tmp_path):
    out = _run(["pps-report"])
    assert out.returncode == 2 and "usage" in out.stderr
    out = _run(["pps-report", str(tmp_path)])
    assert out.returncode == 2 and "summary.json not found" in out.stderr


def test_pps_plugins_name_shows_parameters_with_types_defaults_bounds_and_docs():
    out = _run(["pps-plugins", "trials"])
    assert out.returncode == 0, out.stderr
    assert "stage trials: 3 ways, picked by params.skill = " in out.stdout and " (required)" in out.stdout
    assert "stage trials skill=reach: " in out.stdout and "from plugin 'reach' (ppsframework 0.1.0)" in out.stdout
    assert "stage trials skill=tree: " in out.stdout and "stage trials skill=grasp: " in out.stdout
    out.stdout = out.stdout[out.stdout.index("stage trials skill=reach"):]
    out.stdout = out.stdout[:out.stdout.find("\nstage trials skill=", 1)]
    assert "    trials: int = 40   [allowed: >= 1]" in out.stdout
    assert "    detector_from: Optional[str] = None   [allowed: None: the latest earlier stage producing " \
        "bump_detector; the name of an earlier stage that produces one; or '' for none]" in out.stdout
    assert "  produces: no artifact" in out.stdout and "  consumes: bump_detector, intersection, obstacles, push, " \
        "selection, speed (each from" in out.stdout
    assert "  produces: approach\n" in _run(["pps-plugins", "learn_cosine"]).stdout
    assert "Repeats after an occlusion" in out.stdout  # the field's own docstring
    out = _run(["pps-plugins", "nope"])
    assert out.returncode == 2 and "unknown plugin 'nope'; registered plugin names: " in out.stderr

"""Nothing lost, nothing silent: the whole run checked before it starts, the run directory checked
before it resumes, edits to stages that have not begun accepted, and writes that fail (a full
disk, a read-only directory) leaving a directory that resumes to the same records."""
from __future__ import annotations

import errno
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from ppsframework import rundir
from ppsframework.config import ConfigError
from ppsframework.curriculum import (ResumeMismatchError, RunDirectoryError, plan_run, run_curriculum,
                                     validate_run)
from ppsframework.records import RecordLog
from tests.test_curriculum import FakeWorld, _cfg, _plugins

BIN = Path(sys.executable).parent
QUIET = dict(log=lambda m: None)


def _run(stages, run_dir, **kw):
    return run_curriculum(_cfg(stages, **kw), run_dir, _plugins(), FakeWorld, **QUIET)


def _count(name, trials=3, **params):
    return {"name": name, "type": "count", "params": {"trials": trials, **params}}


def _records(run_dir):
    return {p.name: p.read_bytes() for p in sorted((run_dir / "records").glob("*.jsonl"))}


# --- validated before any work -----------------------------------------------------------------

@pytest.mark.parametrize("override, message", [
    ("curriculum.stages.reach_random.params.trials=-2",
     r"curriculum stage 2 'reach_random' \(type trials\): stage\.trials\[skill=reach\]\.params\.trials = -2; allowed: >= 1"),
    ("curriculum.stages.aperture_sweep.params.values=[0,1.5]",
     r"stage 12 'aperture_sweep' .*values = \[0\.0, 1\.5\]; allowed: >= 0\.0 and <= 1\.0 \(each\)"),
    ("+curriculum.stages.learn_intersection.params.from_stage=reach_nope",
     r"stage 3 'learn_intersection' .*from_stage = 'reach_nope' names no earlier stage of this "
     r"curriculum; allowed: babble, observe_bumps, reach_random"),
    ("+curriculum.stages.learn_intersection.params.from_stage=learn_nearest",  # a stage that comes later
     r"from_stage = 'learn_nearest' names no earlier stage"),
    ("+curriculum.stages.grasp_wrist.params.approach_from=aperture_sweep",  # names a stage of another artifact
     r"stage 19 'grasp_wrist' .*params\.approach_from = 'aperture_sweep', which produces no approach \(it produces "
     r"aperture\); allowed: learn_cosine, compare_approaches, compare_tie_breaks"),
    ("+curriculum.stages.grasp_methods.params.trails=3",
     r"curriculum stage 44 'grasp_methods' \(type compare\): .*unknown key\(s\) trails; allowed: "),
    ("body.name=baxterr", r"body: unknown body 'baxterr'; registered body names: baxter"),
    ("curriculum.stages.reach_test.params.placements=tset",
     r"stage 9 'reach_test' .*params\.placements = 'tset'; allowed: train, test, eval, practice, .*placement streams"),
    ("placements.practice2=1004", r"placements = .*two streams share a number"),
])
def test_bad_input_anywhere_in_the_run_is_named_before_anything_is_written(tmp_path, override, message):
    from tests.conftest import compose

    with pytest.raises(ConfigError, match=message):
        run_curriculum(compose([override]), tmp_path / "run", _plugins(), FakeWorld, **QUIET)
    assert not (tmp_path / "run").exists()


def test_every_shipped_curriculum_is_valid():
    from tests.conftest import ROOT, compose
    from hydra.core.global_hydra import GlobalHydra

    for option in sorted(p.stem for p in (ROOT / "conf" / "curriculum").glob("*.yaml")):
        GlobalHydra.instance().clear()
        assert plan_run(compose([f"curriculum={option}"]), _plugins()), option


def test_validate_writes_nothing_and_says_what_would_happen(tmp_path):
    out = subprocess.run([str(BIN / "pps-run"), "--validate", "curriculum=tiny", f"hydra.run.dir={tmp_path / 'r'}"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "valid: 20 stages (babble, observe_bumps" in out.stdout and "a new run" in out.stdout
    assert not (tmp_path / "r").exists()
    out = subprocess.run([str(BIN / "pps-run"), "--validate", "curriculum.stages.reach_random.params.trials=-2"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "pps-run: curriculum stage 2 'reach_random'" in out.stderr


# --- resume tolerates edits to what has not begun ----------------------------------------------

def test_stages_not_begun_may_change_and_be_appended(tmp_path):
    crash = [_count("a"), _count("b", trials=4, fail_at=2), _count("c")]
    with pytest.raises(KeyboardInterrupt):
        _run(crash, tmp_path)
    edited = [_count("a"), _count("b", trials=4, fail_at=2), _count("c", trials=5), _count("d", 1)]
    with pytest.raises(KeyboardInterrupt):  # b has begun: it keeps its params (and crashes again)
        _run(edited, tmp_path)
    started = json.loads((tmp_path / "run.json").read_text())
    assert [s["params"]["trials"] for s in started["config"]["curriculum"]["stages"].values()] == [3, 4, 5, 1]
    assert started["edits"][0]["stages"] == ["c", "d"]


def test_a_resume_that_edits_the_curriculum_records_its_overrides_and_pps_seeds_names_them(tmp_path):
    """run.json keeps the overrides the run began with and, per edit, those of the resume that
    made it, so a directory continued with another experiment says how; pps-seeds names both."""
    from ppsframework.seeds import write_seeds_report

    run_curriculum(_cfg([_count("a")]), tmp_path, _plugins(), FakeWorld, overrides=["seed=0", "x=1"], **QUIET)
    run_curriculum(_cfg([_count("a")]), tmp_path, _plugins(), FakeWorld, overrides=["seed=0", "x=2"], **QUIET)
    started = json.loads((tmp_path / "run.json").read_text())
    assert "edits" not in started, "a resume that changes nothing is not an edit"
    run_curriculum(_cfg([_count("a"), _count("b", 2)]), tmp_path, _plugins(), FakeWorld,
                   overrides=["seed=0", "experiment=more"], **QUIET)
    started = json.loads((tmp_path / "run.json").read_text())
    assert started["overrides"] == ["seed=0", "x=1"]
    assert [(e["stages"], e["overrides"]) for e in started["edits"]] == [(["b"], ["seed=0", "experiment=more"])]
    commit = started["edits"][0]["commit"]
    text = write_seeds_report([tmp_path], tmp_path / "seeds").read_text()
    assert f"; overrides: x=1; then at {commit}: experiment=more)" in text


def test_a_resume_at_another_commit_that_runs_stages_is_recorded_though_the_curriculum_is_the_same(
        tmp_path, monkeypatch):
    """Code that decides records (a stopping rule, say) may change between commits while the
    curriculum does not: run.json still says at which commit the stages after it ran."""
    from ppsframework import rundir

    crash = [_count("a"), _count("b", trials=4, fail_at=2)]
    monkeypatch.setattr(rundir, "_commit", lambda: "aaaaaaa")
    with pytest.raises(KeyboardInterrupt):
        _run(crash, tmp_path)
    with pytest.raises(KeyboardInterrupt):  # the same commit again: not an edit
        _run(crash, tmp_path)
    assert "edits" not in json.loads((tmp_path / "run.json").read_text())
    monkeypatch.setattr(rundir, "_commit", lambda: "bbbbbbb")
    for _ in range(2):  # recorded once, when the commit changed
        with pytest.raises(KeyboardInterrupt):
            _run(crash, tmp_path)
    started = json.loads((tmp_path / "run.json").read_text())
    assert started["commit"] == "aaaaaaa"
    assert [(e["commit"], e["stages"]) for e in started["edits"]] == [("bbbbbbb", [])]
    finished = tmp_path / "finished"
    _run([_count("a")], finished)
    monkeypatch.setattr(rundir, "_commit", lambda: "ccccccc")  # nothing left to run: nothing recorded
    _run([_count("a")], finished)
    assert "edits" not in json.loads((finished / "run.json").read_text())


def test_a_stage_whose_files_were_removed_and_that_left_the_curriculum_leaves_the_summary(tmp_path):
    """Its records and checkpoint gone, a finished stage may leave the curriculum (it has not
    begun as far as the directory shows); summary.json then drops its old figures."""
    _run([_count("a"), _count("b"), _count("c")], tmp_path)
    assert list(json.loads((tmp_path / "summary.json").read_text())["stages"]) == ["a", "b", "c"]
    for f in ("records/c.jsonl", "checkpoints/c.json"):
        (tmp_path / f).unlink()
    summary = _run([_count("a"), _count("b")], tmp_path)
    assert list(summary["stages"]) == ["a", "b"]
    assert list(json.loads((tmp_path / "summary.json").read_text())["stages"]) == ["a", "b"]


def test_a_run_recorded_before_the_object_fields_resumes_and_a_changed_object_is_refused(tmp_path):
    """run.json of a run made before blocks had ``shape`` and ``yaw_deg``: it resumes (their
    defaults mean what their absence meant); a block of another shape is another configuration."""
    _run([_count("a"), _count("b")], tmp_path)
    path = tmp_path / "run.json"
    started = json.loads(path.read_text())
    for block in started["config"]["scene"]["blocks"]:
        assert block.pop("shape") == "box" and block.pop("yaw_deg") == 0.0
    path.write_text(json.dumps(started))
    _run([_count("a"), _count("b"), _count("c")], tmp_path)  # resumes, and runs the new stage
    assert (tmp_path / "checkpoints" / "c.json").exists()
    cfg = _cfg([_count("a"), _count("b"), _count("c")])
    cfg.scene.blocks[0].shape = "cylinder"
    cfg.scene.blocks[0].size = [0.04, 0.04, 0.10]
    with pytest.raises(ResumeMismatchError, match=r"differs in: scene"):
        run_curriculum(cfg, tmp_path, _plugins(), FakeWorld, **QUIET)


def test_a_run_recorded_before_the_placement_streams_were_configured_resumes(tmp_path):
    """run.json of a run made while the streams were fixed in code has no ``placements``: it
    resumes (the streams it had are today's), and run.json then records them, which the workers
    read; other streams are another configuration."""
    _run([_count("a")], tmp_path)
    path = tmp_path / "run.json"
    started = json.loads(path.read_text())
    assert started["config"].pop("placements")["practice7"] == 1010
    path.write_text(json.dumps(started))
    run_curriculum(_cfg([_count("a")]), tmp_path, _plugins(), FakeWorld, **QUIET)
    assert json.loads(path.read_text())["config"]["placements"]["train"] == 1001
    cfg = _cfg([_count("a"), _count("b")])
    cfg.placements.train = 1
    with pytest.raises(ResumeMismatchError, match=r"differs in: placements"):
        run_curriculum(cfg, tmp_path, _plugins(), FakeWorld, **QUIET)


def test_a_run_resumes_with_streams_added_since_but_not_with_one_renumbered(tmp_path):
    _run([_count("a")], tmp_path)
    path = tmp_path / "run.json"
    started = json.loads(path.read_text())
    del started["config"]["placements"]["objects4"]  # a stream added after the run began
    path.write_text(json.dumps(started))
    run_curriculum(_cfg([_count("a"), _count("b")]), tmp_path, _plugins(), FakeWorld, **QUIET)
    assert json.loads(path.read_text())["config"]["placements"]["objects4"] == 1014
    cfg = _cfg([_count("a"), _count("b"), _count("c")])
    cfg.placements.objects4 = 2014
    with pytest.raises(ResumeMismatchError, match=r"differs in: placements"):
        run_curriculum(cfg, tmp_path, _plugins(), FakeWorld, **QUIET)


def test_a_stage_spelled_otherwise_but_meaning_the_same_resumes(tmp_path):
    """A finished stage whose params the configuration now leaves at their defaults (or wires as
    they were named) is the same stage: the run resumes, and run.json records the new spelling."""
    _run([_count("a", trials=5), _count("b")], tmp_path)
    said = []
    spelled = [{"name": "a", "type": "count", "params": {}}, _count("b"), _count("c")]  # trials=5 is the default
    run_curriculum(_cfg(spelled), tmp_path, _plugins(), FakeWorld, log=said.append)
    assert (tmp_path / "checkpoints" / "c.json").exists()
    assert any("stages not yet begun changed or added: c" in m for m in said)
    started = json.loads((tmp_path / "run.json").read_text())
    assert started["config"]["curriculum"]["stages"]["a"]["params"] == {}
    with pytest.raises(ResumeMismatchError, match="stage 0 'a' has finished there, .*has other params"):
        _run([_count("a", trials=4), _count("b"), _count("c")], tmp_path)


@pytest.mark.parametrize("change, what", [
    ([_count("a", trials=4), _count("b")], "stage 0 'a' has finished there, and in this configuration stage 0 has other params"),
    ([_count("b")], "stage 0 'a' has finished there, and in this configuration stage 0 is now 'b'"),
    ([_count("z"), _count("a"), _count("b")], "stage 0 'a' has finished there"),
])
def test_a_stage_that_has_begun_cannot_change(tmp_path, change, what):
    _run([_count("a"), _count("b")], tmp_path)
    with pytest.raises(ResumeMismatchError, match=what):
        _run(change, tmp_path)


def test_other_library_versions_are_refused_while_stages_remain(tmp_path, monkeypatch):
    with pytest.raises(KeyboardInterrupt):
        _run([_count("a", trials=4, fail_at=2)], tmp_path)
    real = rundir.installed_versions
    monkeypatch.setattr(rundir, "installed_versions", lambda plugins=None: {**real(plugins), "numpy": "0.0.1"})
    with pytest.raises(ResumeMismatchError, match=r"other library versions \(numpy .* -> 0\.0\.1\).*"
                                                  r"resume\.allow_version_change=true"):
        _run([_count("a", trials=4, fail_at=2)], tmp_path)
    from tests.conftest import compose  # told to go on, it goes on

    cfg = _cfg([_count("a", trials=4)])
    cfg.resume.allow_version_change = True
    (tmp_path / "run.json").write_text(json.dumps({**json.loads((tmp_path / "run.json").read_text()),
                                                    "config": rundir.fingerprint(cfg)}))
    run_curriculum(cfg, tmp_path, _plugins(), FakeWorld, **QUIET)
    assert (tmp_path / "checkpoints" / "a.json").exists()


def test_run_json_records_core_library_versions(tmp_path):
    _run([_count("a")], tmp_path)
    versions = json.loads((tmp_path / "run.json").read_text())["versions"]
    for name in ("sapien", "numpy", "scipy", "open3d", "opencv-python-headless", "py_trees", "pluggy",
                 "hydra-core", "ppsframework"):
        assert versions[name][0].isdigit(), (name, versions[name])


def test_run_json_records_the_renderer_and_says_unknown_without_dpkg(tmp_path, monkeypatch):
    import shutil
    import subprocess

    _run([_count("a")], tmp_path)
    said = json.loads((tmp_path / "run.json").read_text())["renderer"]
    if shutil.which("dpkg-query") and subprocess.run(["dpkg-query", "-W", "mesa-vulkan-drivers"],
                                                     capture_output=True).returncode == 0:
        assert said.startswith("mesa-vulkan-drivers ") and said.split()[1][0].isdigit(), said
    else:
        assert said == "unknown"

    def no_dpkg(*a, **k):
        raise FileNotFoundError("dpkg-query")

    monkeypatch.setattr(subprocess, "run", no_dpkg)
    assert rundir.renderer() == "unknown"


# --- resume checks the run directory -----------------------------------------------------------

def test_a_cut_last_stage_is_run_again_to_the_same_records(tmp_path):
    stages = [_count("a"), _count("b", trials=5)]
    _run(stages, tmp_path / "full")
    damaged = tmp_path / "damaged"
    _run(stages, damaged)
    path = damaged / "records" / "b.jsonl"
    raw = path.read_bytes()
    path.write_bytes(raw[:raw.rindex(b"\n", 0, len(raw) - 1) + 8])  # a complete line lost, a partial one left
    said = []
    run_curriculum(_cfg(stages), damaged, _plugins(), FakeWorld, log=said.append)
    assert any("holds 4 complete records" in m and "wrote 5" in m for m in said)
    assert any("dropped 7 bytes after the last complete record" in m for m in said)
    assert _records(damaged) == _records(tmp_path / "full")


def test_damage_to_a_stage_later_stages_built_on_is_refused_naming_the_file(tmp_path):
    stages = [_count("a", trials=4), _count("b")]
    _run(stages, tmp_path)
    path = tmp_path / "records" / "a.jsonl"
    path.write_bytes(path.read_bytes()[:-5])
    with pytest.raises(RunDirectoryError, match=r"records/a\.jsonl: holds 3 complete records .* wrote 4"):
        _run(stages, tmp_path)
    from ppsframework.cli import write_report

    report = write_report(tmp_path, _plugins()).read_text()  # pps-report draws it, and says so
    assert "This run directory is damaged" in report and "a.jsonl: holds 3 complete records" in report


class GraphStage:
    """Writes a stand-in graph file, as a babbling stage writes the real one."""

    needs_world = False

    def __init__(self, params):
        self.params = params

    def run(self, ctx):
        ctx.artifacts.graph_path.write_bytes(b"nodes" * 100)
        ctx.records.append({"wrote": True})
        return {"trials": 1}


def _graph_plugins():
    from ppsframework.hookspecs import hookimpl

    class Plugin:
        @hookimpl
        def pps_register_stages(self, registry):
            registry.add("graph", GraphStage)

    from tests.test_curriculum import CountPlugin
    from ppsframework.plugin_manager import build_plugin_manager

    return build_plugin_manager([CountPlugin(), Plugin()])


@pytest.mark.parametrize("damage, what", [
    (lambda g: g.unlink(), r"graph\.npz: missing; stage 'g' finished with a graph of 500 bytes"),
    (lambda g: g.write_bytes(b"x" * 500), r"graph\.npz: is not the graph stage 'g' finished with"),
])
def test_a_missing_or_changed_graph_is_refused(tmp_path, damage, what):
    stages = [{"name": "g", "type": "graph"}]
    run_curriculum(_cfg(stages), tmp_path, _graph_plugins(), FakeWorld, **QUIET)
    damage(tmp_path / "graph.npz")
    with pytest.raises(RunDirectoryError, match=what):
        run_curriculum(_cfg(stages), tmp_path, _graph_plugins(), FakeWorld, **QUIET)


def test_every_run_file_has_one_mode(tmp_path):
    from tests.test_graph import linear_graph

    _run([_count("a")], tmp_path)
    linear_graph(20)[0].save(tmp_path / "graph.npz")
    modes = {p.name: stat.S_IMODE(p.stat().st_mode) for p in tmp_path.rglob("*") if p.is_file()}
    assert len(set(modes.values())) == 1, modes


# --- writes that fail --------------------------------------------------------------------------

def _drill(tmp_path, monkeypatch, stages, owner, attr, failing, match):
    """Run ``stages`` with ``owner.attr`` replaced by ``failing`` (a write that fails): the run ends
    with an OSError matching ``match``; run again with the real write, its records are those of an
    uninterrupted run."""
    _run(stages, tmp_path / "full")
    real = getattr(owner, attr)
    monkeypatch.setattr(owner, attr, failing(real))
    with pytest.raises(OSError, match=match):
        _run(stages, tmp_path / "part")
    monkeypatch.setattr(owner, attr, real)
    _run(stages, tmp_path / "part")
    assert _records(tmp_path / "part") == _records(tmp_path / "full")


def test_a_full_disk_ends_with_an_error_and_the_run_resumes_to_the_same_records(tmp_path, monkeypatch):
    def disk_fills(real_append):
        calls = {"n": 0}

        def append(self, record):
            calls["n"] += 1
            if calls["n"] == 4:  # half a line reaches the disk, then the disk is full
                self._f.write('{"i":3,"x":0.')
                self._f.flush()
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.path))
            return real_append(self, record)
        return append

    _drill(tmp_path, monkeypatch, [_count("a", trials=6)], RecordLog, "append", disk_fills,
           "No space left on device")


def test_a_read_only_directory_ends_with_an_error_and_the_run_resumes(tmp_path, monkeypatch):
    import ppsframework.curriculum as curriculum

    def read_only(real):
        def write(path, data):
            if Path(path).name == "b.json":
                raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(path))
            return real(path, data)
        return write

    _drill(tmp_path, monkeypatch, [_count("a", trials=3), _count("b", trials=2)], curriculum,
           "write_json_atomic", read_only, "Read-only file system")
    assert (tmp_path / "part" / "checkpoints" / "b.json").exists()


def test_validate_run_reports_a_resumable_directory(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        _run([_count("a"), _count("b", fail_at=1)], tmp_path)
    lines = validate_run(_cfg([_count("a"), _count("b", fail_at=1)]), tmp_path, _plugins())
    assert lines[-1] == f"{tmp_path}: resumes after 1 finished stages (a last)"

"""One writer per run directory: a second writer is refused at once, naming the first; a killed
writer leaves no stale lock; readers never wait; records two writers mixed are found before any
stage runs; and no user's mistake, in any console script, ends in a traceback."""
from __future__ import annotations

import errno
import fcntl
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from ppsframework import rundir
from ppsframework.curriculum import RunDirectoryError, run_curriculum, validate_run
from tests.test_curriculum import FakeWorld, _cfg, _plugins

BIN = Path(sys.executable).parent
QUIET = dict(log=lambda m: None)


def _count(name, trials=3):
    return {"name": name, "type": "count", "params": {"trials": trials}}


@pytest.fixture
def holder():
    """Start a process that takes the lock of a directory and waits; ``kill()`` ends it."""
    procs = []

    def start(run_dir: Path, command: str = "pps-run curriculum=tiny"):
        code = textwrap.dedent(f"""
            import sys, time
            from ppsframework import rundir
            rundir.lock_run_dir({str(run_dir)!r}, {command!r})
            print("locked", flush=True)
            time.sleep(600)
        """)
        proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "locked"
        procs.append(proc)
        return proc

    yield start
    for p in procs:
        p.kill()
        p.wait()


def test_a_second_writer_is_refused_naming_the_first_and_a_killed_one_leaves_no_lock(tmp_path, holder):
    proc = holder(tmp_path, "pps-run seed=3")
    with pytest.raises(rundir.RunDirectoryInUse) as err:
        rundir.lock_run_dir(tmp_path)
    text = str(err.value)
    assert f"{tmp_path} is in use by pid {proc.pid} on host " in text
    assert "(pps-run seed=3); wait for it, or choose another hydra.run.dir" in text
    assert rundir.writer(tmp_path).startswith(f"pid {proc.pid} on host ")
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert rundir.writer(tmp_path) is None  # the lock died with its holder
    with rundir.writing(tmp_path, "me"):
        info = json.loads((tmp_path / rundir.LOCK_NAME).read_text())
        assert info["pid"] == os.getpid() and info["command"] == "me" and info["host"]
        assert rundir.writer(tmp_path) is None  # this process is the writer: not "someone else"
    assert str(tmp_path.resolve()) not in rundir._HELD


def test_a_curriculum_into_a_directory_in_use_is_refused_before_anything_is_written(tmp_path, holder):
    holder(tmp_path)
    with pytest.raises(rundir.RunDirectoryInUse):
        run_curriculum(_cfg([_count("a")]), tmp_path, _plugins(), FakeWorld, **QUIET)
    assert sorted(p.name for p in tmp_path.iterdir()) == [rundir.LOCK_NAME]
    lines = validate_run(_cfg([_count("a")]), tmp_path, _plugins())  # a reader says so, and does not wait
    assert any("is being written now by pid" in line for line in lines)


def test_a_reader_for_a_moment_does_not_turn_a_writer_away(tmp_path):
    fd = os.open(tmp_path / rundir.LOCK_NAME, os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_SH)  # as writer() holds it, but here until the writer has asked
    try:
        with pytest.raises(rundir.RunDirectoryInUse):
            rundir.lock_run_dir(tmp_path)  # held past the grace: refused
    finally:
        os.close(fd)
    with rundir.writing(tmp_path):
        pass


def test_a_filesystem_without_locks_is_refused_with_the_remedy_or_run_unlocked_when_told(tmp_path, monkeypatch):
    def no_locks(fd, op):
        raise OSError(errno.ENOLCK, os.strerror(errno.ENOLCK))

    monkeypatch.setattr(fcntl, "flock", no_locks)
    with pytest.raises(rundir.LockUnsupported, match=r"does not support file locks .*resume\.allow_unlocked=true"):
        run_curriculum(_cfg([_count("a")]), tmp_path / "r", _plugins(), FakeWorld, **QUIET)
    assert not (tmp_path / "r" / "run.json").exists()
    cfg = _cfg([_count("a")])
    cfg.resume.allow_unlocked = True
    said = []
    run_curriculum(cfg, tmp_path / "r", _plugins(), FakeWorld, log=said.append)
    assert any("going on UNLOCKED" in m for m in said)
    assert (tmp_path / "r" / "checkpoints" / "a.json").exists()


# --- records two writers mixed ---------------------------------------------------------------

def test_records_two_writers_mixed_in_a_finished_stage_are_refused_before_any_stage_runs(tmp_path):
    stages = [_count("a", trials=4), _count("b", trials=4)]
    run_curriculum(_cfg(stages[:1]), tmp_path, _plugins(), FakeWorld, **QUIET)
    path = tmp_path / "records" / "a.jsonl"
    lines = path.read_bytes().splitlines(keepends=True)
    path.write_bytes(b"".join(lines[:2] + lines[:1] + lines[2:]))  # a second writer's first record
    # the checkpoint as the first writer wrote it: its own count, the bytes on disk then
    ckpt = tmp_path / "checkpoints" / "a.json"
    data = json.loads(ckpt.read_text())
    data["files"]["records_bytes"] = path.stat().st_size
    ckpt.write_text(json.dumps(data))
    with pytest.raises(RunDirectoryError, match=r"records/a\.jsonl: record 2 \(line 3\) has i=0 where 2 follows 1: "
                                                r"two runs wrote this file at once"):
        run_curriculum(_cfg(stages), tmp_path, _plugins(), FakeWorld, **QUIET)
    assert not (tmp_path / "records" / "b.jsonl").exists()


def test_more_records_than_a_finished_stage_wrote_are_refused(tmp_path):
    run_curriculum(_cfg([_count("a", trials=3)]), tmp_path, _plugins(), FakeWorld, **QUIET)
    path = tmp_path / "records" / "a.jsonl"
    path.write_bytes(path.read_bytes() + b'{"i":3,"x":0.5}\n')
    with pytest.raises(RunDirectoryError, match=r"holds 4 complete records .* wrote 3 .*another run appended"):
        run_curriculum(_cfg([_count("a", trials=3)]), tmp_path, _plugins(), FakeWorld, **QUIET)


def test_a_stage_begun_with_mixed_records_is_refused_and_removing_them_runs_it_again(tmp_path):
    stages = [_count("a"), _count("b", trials=5)]
    run_curriculum(_cfg(stages), tmp_path / "full", _plugins(), FakeWorld, **QUIET)
    part = tmp_path / "part"
    run_curriculum(_cfg(stages), part, _plugins(), FakeWorld, **QUIET)
    (part / "checkpoints" / "b.json").unlink()
    path = part / "records" / "b.jsonl"
    lines = path.read_bytes().splitlines(keepends=True)
    path.write_bytes(b"".join(lines[:3] + lines[:2]))  # two writers, each from the start
    with pytest.raises(RunDirectoryError, match=r"b\.jsonl: record 3 \(line 4\) has i=0 .*removing this file runs it again"):
        run_curriculum(_cfg(stages), part, _plugins(), FakeWorld, **QUIET)
    path.unlink()
    run_curriculum(_cfg(stages), part, _plugins(), FakeWorld, **QUIET)
    assert path.read_bytes() == (tmp_path / "full" / "records" / "b.jsonl").read_bytes()


def test_numbering_is_judged_only_on_numbered_complete_records():
    assert rundir.numbering_problem(b'{"i":5,"x":1}\n{"i":6}\n{"i":7,"y"') is None  # a cut last line
    assert rundir.numbering_problem(b'{"q":1}\n{"q":2}\n') is None  # a stage's own form: not judged
    assert "has i=5 where 7 follows 6" in rundir.numbering_problem(b'{"i":5}\n{"i":6}\n{"i":5}\n')


# --- the console scripts -----------------------------------------------------------------------

def _run(*args, **kw):
    return subprocess.run([str(BIN / args[0]), *args[1:]], capture_output=True, text=True, timeout=300, **kw)


def test_pps_run_into_a_directory_in_use_is_refused_at_once_before_hydra_writes(tmp_path, holder):
    holder(tmp_path, "pps-run curriculum=tiny")
    out = _run("pps-run", f"hydra.run.dir={tmp_path}", "curriculum=tiny")
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip().splitlines() == [
        f"pps-run: {tmp_path} is in use by " + out.stderr.split(" is in use by ", 1)[1].strip()]
    assert "(pps-run curriculum=tiny); wait for it, or choose another hydra.run.dir" in out.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == [rundir.LOCK_NAME]  # no .hydra/, no log


def test_a_sweep_refuses_each_job_whose_directory_is_in_use_one_line_each(tmp_path, holder):
    sweep = tmp_path / "sweep"
    for seed in (0, 1):
        holder(sweep / f"s{seed}")
    out = _run("pps-run", "-m", f"hydra.sweep.dir={sweep}", "hydra.sweep.subdir=s${seed}",
               "seed=0,1", "curriculum=babble", "curriculum.stages.babble.params.nodes=5")
    assert out.returncode == 2, out.stderr[-2000:]
    refused = [line for line in out.stderr.splitlines() if " is in use by pid " in line]
    assert len(refused) == 2 and all(line.startswith("pps-run: ") for line in refused), out.stderr
    assert "Traceback" not in out.stderr
    assert not (sweep / "s0" / "run.json").exists()


@pytest.mark.parametrize("args, code, said", [
    (["pps-run", "--validate", "body=nobody"], 2, "pps-run: In 'config': Could not find 'body/nobody'"),
    (["pps-run", "--validate", "seed=abc"], 2, "Value 'abc' of type 'str' could not be converted to Integer"),
    (["pps-run", "--validate", "nokey=1"], 2, "pps-run: Could not override 'nokey'."),
    (["pps-run", "--validate", "hydra.run.dir=["], 2, "pps-run: no viable alternative at input '['"),
    (["pps-run", "--validate", "curriculum.stages.reach_random.params.trials=abc"], 2,
     "pps-run: curriculum stage 2 'reach_random' (type trials): stage.trials[skill=reach].params.trials"),
    (["pps-run", "body=nobody"], 1, "Could not find 'body/nobody'"),  # Hydra's own message
    (["pps-run", "seed=abc"], 1, "Value 'abc' of type 'str' could not be converted to Integer"),
    (["pps-look", "body.name=nobody"], 2, "pps-look: unknown body 'nobody'"),
    (["pps-report", "/nonexistent/run"], 2, "pps-report: /nonexistent/run/summary.json not found"),
    (["pps-seeds", "/nonexistent/run"], 2, "pps-seeds: /nonexistent/run does not exist"),
    (["pps-plugins", "nobody"], 2, "pps-plugins: unknown plugin 'nobody'"),
])
def test_no_user_mistake_ends_in_a_traceback(tmp_path, args, code, said):
    out = _run(*args, cwd=tmp_path)
    assert out.returncode == code, out.stderr[-2000:]
    assert said in out.stderr and "Traceback" not in out.stderr, out.stderr[-2000:]


@pytest.mark.parametrize("files", [
    {"summary.json": "garbage", "run.json": "{}"},
    {"summary.json": "{}", "run.json": "[1, 2]"},
    {"summary.json": '{"stages": {}}', "run.json": '{"started": "x"}'},
])
def test_a_directory_that_is_not_a_run_is_named_by_every_reader(tmp_path, files):
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    for script, prog in (("pps-report", "pps-report"), ("pps-seeds", "pps-seeds")):
        out = _run(script, str(tmp_path))
        assert out.returncode == 2, (script, out.stderr[-2000:])
        assert out.stderr.startswith(f"{prog}: ") and "Traceback" not in out.stderr, out.stderr[-2000:]
        assert "is not a ppsframework run file" in out.stderr or "not a run directory" in out.stderr
    out = _run("pps-run", "--validate", f"hydra.run.dir={tmp_path}")
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr[-2000:]


def test_pps_report_says_when_a_directory_is_being_written(tmp_path, holder):
    run_curriculum(_cfg([_count("a")]), tmp_path, _plugins(), FakeWorld, **QUIET)
    holder(tmp_path)
    out = _run("pps-report", str(tmp_path))
    assert "is being written now by pid" in out.stderr and "the stages finished so far" in out.stderr

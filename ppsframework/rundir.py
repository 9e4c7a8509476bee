"""The run directory's claims checked against what is on disk, before a run resumes or a report
is drawn: ``run.json`` (the configuration and library versions a run started with), each finished
stage's checkpoint (how many records, how many bytes, the graph's digest) and the files they name.

Nothing here runs a stage; the curriculum manager asks :func:`check_resume` and :func:`inspect`
before it builds a world, and ``pps-report`` asks :func:`inspect` before it draws.

One writer at a time: a command that writes a run directory first takes :func:`lock_run_dir`, an
exclusive ``flock`` on ``run.lock`` there (it dies with its holder, so a killed run leaves no stale
lock) whose file names the holder; readers ask :func:`writer` and never take it.
"""
from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import os
import re
import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from omegaconf import DictConfig, OmegaConf

from ppsframework.config import stage_specs
from ppsframework.records import complete_records, write_json_atomic


class ResumeMismatchError(RuntimeError):
    """The run directory was started with a configuration or libraries this run cannot continue."""


class RunDirectoryError(RuntimeError):
    """A finished stage's files are not what its checkpoint says, and cannot be repaired here."""


class RunDirectoryInUse(RunDirectoryError):
    """Another process holds the run directory's lock: it is writing there now."""


class LockUnsupported(RunDirectoryError):
    """The run directory's filesystem refuses file locks (some NFS set-ups)."""


#: The lock file in a run directory: held (``flock``, exclusive) by the process writing there, and
#: holding a line of JSON that names it (host, pid, start time, command).
LOCK_NAME = "run.lock"

#: How long a writer tries again before it refuses: a reader (:func:`writer`) holds a shared lock
#: for a moment, which must not turn a writer away.
_READER_GRACE_S = 0.25

_HELD: dict[str, int] = {}  # run directory (resolved) -> the open, locked file of this process


def _holder_text(info: dict | None) -> str:
    if not info:
        return "another process (it has not yet written its name)"
    since = str(info.get("started", "?"))
    if since[:10] == time.strftime("%Y-%m-%d"):
        since = since[11:]
    return (f"pid {info.get('pid', '?')} on host {info.get('host', '?')} since {since} "
            f"({info.get('command', '?')})")


def _read_holder(fd: int) -> dict | None:
    try:
        raw = os.pread(fd, 1 << 16, 0)
        return json.loads(raw) if raw.strip() else None
    except (OSError, ValueError):
        return None


def lock_run_dir(run_dir: Path, command: str | None = None, *, allow_unlocked: bool = False,
                 log: Callable[[str], None] = print) -> None:
    """Take the exclusive lock of ``run_dir`` (made if missing) for this process, or refuse.

    The lock is ``flock`` on ``run_dir/run.lock``: the operating system lets it go when this
    process ends, however it ends.  Taken again by the process that holds it, it is a no-op.
    Raises :class:`RunDirectoryInUse` naming the holder when another process writes there, and
    :class:`LockUnsupported` when the filesystem has no locks (unless ``allow_unlocked``: then the
    run goes on unlocked and says so through ``log``).
    """
    run_dir = Path(run_dir)
    key = str(run_dir.resolve())
    if key in _HELD:
        return
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / LOCK_NAME
    fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
    deadline = time.monotonic() + _READER_GRACE_S
    while True:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            break
        except BlockingIOError:
            if time.monotonic() < deadline:
                time.sleep(0.01)
                continue
            info = _read_holder(fd)
            os.close(fd)
            raise RunDirectoryInUse(f"{run_dir} is in use by {_holder_text(info)}; wait for it, or "
                                    "choose another hydra.run.dir") from None
        except OSError as exc:
            os.close(fd)
            if exc.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL):
                raise
            if not allow_unlocked:
                raise LockUnsupported(
                    f"{run_dir}: its filesystem does not support file locks (flock: "
                    f"{os.strerror(exc.errno)}), so a second run into it could not be refused. Use a "
                    "run directory on a local disk or on a filesystem with locking (NFS: mount without "
                    "'nolock', with a lock daemon), or go on unlocked with resume.allow_unlocked=true "
                    "(then make sure that no other run writes there)") from None
            log(f"{run_dir}: its filesystem does not support file locks; going on UNLOCKED as told "
                "(resume.allow_unlocked=true): no other run may write there meanwhile")
            return
    info = {"host": socket.gethostname(), "pid": os.getpid(), "started": time.strftime("%Y-%m-%d %H:%M:%S"),
            "command": command or " ".join([Path(sys.argv[0]).name, *sys.argv[1:]])}
    os.ftruncate(fd, 0)
    os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
    _HELD[key] = fd


@contextlib.contextmanager
def writing(run_dir: Path, command: str | None = None, *, allow_unlocked: bool = False,
            log: Callable[[str], None] = print):
    """Hold ``run_dir``'s lock for the ``with`` block (:func:`lock_run_dir`); a lock this process
    already held before it stays held after it."""
    held = str(Path(run_dir).resolve()) in _HELD
    lock_run_dir(run_dir, command, allow_unlocked=allow_unlocked, log=log)
    try:
        yield
    finally:
        if not held:
            unlock_run_dir(run_dir)


def unlock_run_dir(run_dir: Path) -> None:
    """Let go of ``run_dir``'s lock if this process holds it (the holder's name stays in the file,
    for the record; it no longer counts)."""
    fd = _HELD.pop(str(Path(run_dir).resolve()), None)
    if fd is not None:
        os.close(fd)


def writer(run_dir: Path) -> str | None:
    """Who is writing ``run_dir`` now ("pid 1234 on host X since 15:40:02 (pps-run ...)"), or None:
    for the commands that only read it.  Asks with a shared lock held for a moment, never waits."""
    path = Path(run_dir) / LOCK_NAME
    if str(Path(run_dir).resolve()) in _HELD:
        return None  # this process is the writer
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return _holder_text(_read_holder(fd))
        except OSError:
            return None  # no locks on this filesystem: nobody can be seen holding one
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


#: The libraries whose versions can change what a run records (simulation, rendering, numerics,
#: perception) or how it is configured and composed.
CORE_DISTRIBUTIONS = ("sapien", "numpy", "scipy", "open3d", "opencv-python-headless", "py_trees",
                      "pluggy", "hydra-core", "omegaconf", "example-robot-data", "joblib", "matplotlib")

#: Top-level config keys that do not change what a run records.
UNRECORDED_KEYS = ("hydra", "look", "parallel", "resume")


def read_run_file(path: Path, keys: tuple[str, ...] = ()) -> dict:
    """A run directory's JSON file (``run.json``, ``summary.json``, a checkpoint) as a dict with
    ``keys``; one that does not parse or lacks them is a :class:`RunDirectoryError` naming it."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except ValueError as exc:
        raise RunDirectoryError(f"{path} is not a ppsframework run file (it is not JSON: {exc}); "
                                "is its directory a run directory?") from None
    missing = [k for k in keys if not isinstance(data, dict) or k not in data]
    if missing:
        raise RunDirectoryError(f"{path} is not a ppsframework run file (it has no "
                                f"{', '.join(map(repr, missing))}); is its directory a run directory?")
    return data


def installed_versions(plugins: Any = None) -> dict[str, str]:
    """Version of each core library and of each distribution that provides a loaded plugin."""
    from importlib import metadata

    names = set(CORE_DISTRIBUTIONS)
    if plugins is not None:
        names |= {dist.project_name for _, dist in plugins.pm.list_plugin_distinfo()}
    versions = {}
    for name in sorted(names, key=str.lower):
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def fingerprint(cfg: DictConfig) -> dict:
    """The part of the configuration that decides what a run records."""
    c = OmegaConf.to_container(cfg, resolve=True)
    for key in UNRECORDED_KEYS:
        c.pop(key, None)
    stages = (c.get("curriculum") or {}).get("stages") or []
    for stage in stages.values() if isinstance(stages, dict) else stages:
        stage.pop("paper", None)  # the paper's numbers are for the report only
    return c


#: Fields added to the configuration since runs were first recorded, with the value that means
#: what their absence meant: a run directory recorded before them resumes (``check_resume``).
ADDED_BLOCK_DEFAULTS = {"shape": "box", "yaw_deg": 0.0}
#: Top-level config keys added since, with the value every run before them had: the placement
#: streams were fixed in code until they were named in conf/config.yaml (issue 36).
ADDED_CONFIG_DEFAULTS = {"placements": {"train": 1001, "test": 1002, "eval": 1003, "practice": 1004,
                                        "practice2": 1005, "practice3": 1006, "practice4": 1007,
                                        "practice5": 1008, "practice6": 1009, "practice7": 1010}}


def _comparable(config: dict) -> dict:
    """A fingerprint without the fields added since at their defaults (``ADDED_BLOCK_DEFAULTS``,
    ``ADDED_CONFIG_DEFAULTS``)."""
    c = json.loads(json.dumps(config))
    for key, default in ADDED_CONFIG_DEFAULTS.items():
        if key in c and c[key] == default:
            del c[key]
    for block in ((c.get("scene") or {}).get("blocks") or []):
        for key, default in ADDED_BLOCK_DEFAULTS.items():
            if key in block and block[key] == default:
                del block[key]
    return c


def _streams_added(old: dict, new: dict) -> bool:
    """Whether ``new``'s placement streams are ``old``'s with others added: no stage drew from a
    stream the run did not have, so the ones added change nothing begun (one renumbered or
    removed would)."""
    default = ADDED_CONFIG_DEFAULTS["placements"]
    was, now = old.get("placements") or default, new.get("placements") or default
    return all(now.get(name) == number for name, number in was.items())


def _recorded_stages(config: dict) -> list[dict]:
    """The stages of a fingerprint in order, as what decides their records: name, type, params
    (the same for the list an older run.json holds and for stages by name)."""
    return [{k: s[k] for k in ("name", "type", "params")} for s in stage_specs(config.get("curriculum"))]


def checkpoint_path(run_dir: Path, name: str) -> Path:
    return Path(run_dir) / "checkpoints" / f"{name}.json"


def records_path(run_dir: Path, name: str) -> Path:
    return Path(run_dir) / "records" / f"{name}.jsonl"


def begun(run_dir: Path, name: str) -> str | None:
    """``"finished"``, ``"started"`` (records but no checkpoint) or None."""
    if checkpoint_path(run_dir, name).exists():
        return "finished"
    rec = records_path(run_dir, name)
    return "started" if rec.exists() and rec.stat().st_size > 0 else None


def file_digest(path: Path) -> dict:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return {"sha256": h.hexdigest(), "bytes": path.stat().st_size}


def check_resume(cfg: DictConfig, run_dir: Path, plugins: Any = None, *, stages_to_run: bool = True,
                 allow_version_change: bool = False, log: Callable[[str], None] = print,
                 write: bool = True, overrides: list[str] | None = None,
                 meanings: Callable[[list[dict]], list[dict]] | None = None) -> None:
    """Write ``run.json`` on the first run; on a resume, refuse what would change finished work.

    Everything outside the curriculum must be as it was.  In the curriculum, every stage that has
    begun must stand where it stood with the same type and params; stages that have not begun may
    change, and stages may be appended (``run.json`` then records the new curriculum, and under
    ``edits`` when, at which commit and with which overrides; a resume with stages to run at
    another commit than the run's last is an edit too, of no stage).  Library
    versions other than those the run started with are refused while stages remain to run, unless
    ``allow_version_change``.  ``meanings`` turns stage specs into what they do
    (:func:`ppsframework.curriculum.stage_meanings`): a begun stage spelled otherwise but meaning
    the same is the same stage; without it the specs are compared as written.
    """
    path = Path(run_dir) / "run.json"
    fp = fingerprint(cfg)
    if not path.exists():
        if write:
            write_json_atomic(path, {"config": fp, "started": time.strftime("%Y-%m-%d %H:%M:%S"),
                                     "commit": _commit(), "machine": _machine(), "renderer": renderer(),
                                     "versions": installed_versions(plugins),
                                     "overrides": list(overrides or [])})
        return
    started = read_run_file(path, ("config",))
    old = started["config"]
    a, b = _comparable(old), _comparable(fp)
    diff = sorted(k for k in set(a) | set(b) if k != "curriculum" and a.get(k) != b.get(k)
                  and not (k == "placements" and _streams_added(old, fp)))
    if diff:
        raise ResumeMismatchError(
            f"{run_dir} was started with another configuration (differs in: {', '.join(diff)}); "
            "use another hydra.run.dir or the original overrides")
    old_stages = _recorded_stages(old)
    new_stages = _recorded_stages(fp)
    if new_stages != old_stages and meanings is not None:  # spelled otherwise: compare what they do
        old_meant, new_meant = meanings(old_stages), meanings(new_stages)
    else:
        old_meant, new_meant = old_stages, new_stages
    for k, spec in enumerate(old_stages):
        state = begun(run_dir, spec["name"])
        if state is None:
            continue
        mine = new_stages[k] if k < len(new_stages) else None
        if mine != spec and (k >= len(new_meant) or new_meant[k] != old_meant[k]):
            what = ("is no longer in the curriculum" if mine is None else
                    f"is now {mine['name']!r} ({mine['type']})" if mine.get("name") != spec["name"] else
                    "has other params" if mine.get("type") == spec["type"] else "has another type")
            raise ResumeMismatchError(
                f"{run_dir}: stage {k} {spec['name']!r} has {state} there, and in this configuration "
                f"stage {k} {what}; a stage that has begun cannot change (use another hydra.run.dir, "
                "or change only stages that have not begun)")
    if stages_to_run:
        _check_versions(started.get("versions"), installed_versions(plugins), run_dir,
                        allow_version_change, log)
    edited = new_stages != old_stages or fp != old
    if not write or not (edited or stages_to_run):
        return
    last, now = (started.get("edits") or [started])[-1].get("commit"), _commit()
    if edited or now != last:
        changed = [s["name"] for k, s in enumerate(new_meant) if k >= len(old_meant) or old_meant[k] != s]
        if changed or len(new_stages) < len(old_stages):
            log(f"resume: stages not yet begun changed or added: {', '.join(changed) or '(some removed)'}")
        elif fp != old:
            log("resume: this configuration spells some of the run's settings otherwise, meaning the same; "
                "run.json records the new spelling")
        else:  # the same curriculum under other code: the stages still to run are that code's
            log(f"resume: at commit {now}, where the run was last written at {last}; run.json records it")
        started["config"] = fp
        started.setdefault("edits", []).append({"at": time.strftime("%Y-%m-%d %H:%M:%S"), "commit": now,
                                                "stages": changed, "overrides": list(overrides or [])})
        write_json_atomic(path, started)


def _check_versions(then: dict | None, now: dict, run_dir: Path, allow: bool, log) -> None:
    if not then:
        log(f"resume: {run_dir}/run.json records no library versions (an older run); not compared")
        return
    changed = [f"{k} {then.get(k, 'absent')} -> {now.get(k, 'absent')}"
               for k in sorted(set(then) | set(now), key=str.lower) if then.get(k) != now.get(k)]
    if not changed:
        return
    if not allow:
        raise ResumeMismatchError(
            f"{run_dir} was started with other library versions ({'; '.join(changed)}); the records of "
            "the stages still to run could differ from an uninterrupted run's. Install the versions of "
            "run.json (constraints.txt), or go on anyway with resume.allow_version_change=true")
    log(f"resume: library versions differ from run.json ({'; '.join(changed)}); going on as told")


@dataclass
class Damage:
    """What is wrong with one file of a finished stage, and whether re-running the stage mends it."""

    stage: str
    path: Path
    what: str
    repairable: bool

    def __str__(self) -> str:
        return f"{self.path}: {self.what}"


def checkpoint_claims(run_dir: Path, name: str, n_records: int) -> dict:
    """What a finished stage's checkpoint says of its files (checked by :func:`inspect`)."""
    claims: dict[str, Any] = {"records": n_records}
    rec = records_path(run_dir, name)
    claims["records_bytes"] = rec.stat().st_size if rec.exists() else 0
    graph = Path(run_dir) / "graph.npz"
    if graph.exists():
        claims["graph"] = file_digest(graph)
    return claims


_NUMBER = re.compile(rb'\{"i":(-?\d+)[,}]')


def numbering_problem(raw: bytes) -> str | None:
    """What is wrong with the numbering of a stage's records (each numbered by its ``i``, the first
    key, one more than the record before), or None.  Two processes appending to one file, or a
    file edited by hand, show here; a file whose records are not numbered so is not judged."""
    previous = None
    complete = raw[:raw.rfind(b"\n") + 1]  # a last line cut short is the trial in flight at a crash
    for k, line in enumerate(complete.splitlines()):
        m = _NUMBER.match(line)
        if m is None:  # the first record unnumbered: a stage's own form, not judged
            return None if previous is None else \
                f"record {k} (line {k + 1}) has no number where record {k - 1} had i={previous}"
        i = int(m.group(1))
        if previous is not None and i != previous + 1:
            return (f"record {k} (line {k + 1}) has i={i} where {previous + 1} follows {previous}: "
                    "two runs wrote this file at once, or it was edited")
        previous = i
    return None


def inspect(run_dir: Path, names: list[str]) -> list[Damage]:
    """Every finished stage's records against its checkpoint (bytes, how many, their numbering),
    the records of a stage begun and not finished (their numbering), and the graph against the
    digest of the last finished stage when no later stage has begun (a later one may be rewriting
    it).  Records of two writers mixed in one file cannot be told apart: that damage is fatal."""
    run_dir = Path(run_dir)
    damages: list[Damage] = []
    states = [begun(run_dir, n) for n in names]
    finished = [k for k, s in enumerate(states) if s == "finished"]
    for k, state in enumerate(states):
        if state != "started":
            continue
        rec = records_path(run_dir, names[k])
        problem = numbering_problem(rec.read_bytes())
        if problem:
            later = "" if not any(states[k + 1:]) else " (and those of every later stage)"
            damages.append(Damage(names[k], rec, f"{problem}; stage {names[k]!r} has not finished, so "
                                  f"removing this file{later} runs it again", repairable=False))
    for k in finished:
        name = names[k]
        ckpt = read_run_file(checkpoint_path(run_dir, name))
        claims = ckpt.get("files")
        if not claims:
            continue  # a checkpoint written before these claims were recorded
        later_begun = any(states[k + 1:])
        rec = records_path(run_dir, name)
        size = rec.stat().st_size if rec.exists() else None
        raw = rec.read_bytes() if size is not None else b""
        lines = raw.count(b"\n")
        problem = numbering_problem(raw)
        if problem:
            damages.append(Damage(name, rec, f"{problem}; the finished stage wrote {claims['records']} "
                                  "records", repairable=False))
        elif size != claims["records_bytes"] or lines != claims["records"]:
            if size is None:
                what = f"missing; the finished stage wrote {claims['records']} records"
            else:
                n = len(complete_records(raw)[0])
                what = (f"holds {n} complete records in {size} bytes; the finished stage wrote "
                        f"{claims['records']} in {claims['records_bytes']} bytes")
                if n > claims["records"] or size > claims["records_bytes"]:
                    what += " (more than it wrote: another run appended to it)"
            shorter = size is not None and size < claims["records_bytes"] and lines <= claims["records"]
            damages.append(Damage(name, rec, what, repairable=not later_begun and shorter))
        if "graph" in claims and k == finished[-1] and not later_begun:
            graph = run_dir / "graph.npz"
            if not graph.exists():
                damages.append(Damage(name, graph, f"missing; stage {name!r} finished with a graph of "
                                      f"{claims['graph']['bytes']} bytes", repairable=False))
            elif file_digest(graph) != claims["graph"]:
                damages.append(Damage(name, graph, f"is not the graph stage {name!r} finished with "
                                      "(its sha256 differs from the checkpoint's)", repairable=False))
    return damages


def repair_or_refuse(run_dir: Path, damages: list[Damage], log: Callable[[str], None] = print) -> None:
    """Re-open a damaged last stage (its checkpoint removed, so it runs again from its complete
    records and appends exactly what is missing); refuse any other damage, naming the file."""
    fatal = [d for d in damages if not d.repairable]
    if fatal:
        raise RunDirectoryError(
            f"{run_dir} is damaged and cannot be resumed as it is:\n  " + "\n  ".join(map(str, fatal))
            + "\nRestore the files, or start a new run directory (another hydra.run.dir).")
    for d in damages:
        log(f"[{d.stage}] {d}; running the stage again from its complete records")
        checkpoint_path(run_dir, d.stage).unlink()


def _commit() -> str:
    import subprocess

    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                             cwd=here, timeout=5)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, cwd=here, timeout=5).stdout.strip()
        return out.stdout.strip() + ("+changes" if dirty else "") if out.returncode == 0 else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def renderer() -> str:
    """The CPU Vulkan driver's package and version where the system says (Debian's
    ``mesa-vulkan-drivers``, lavapipe): pictures, and so every percept and record, may differ
    between its versions.  "unknown" elsewhere."""
    import subprocess

    try:
        out = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "mesa-vulkan-drivers"], capture_output=True,
                             text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"mesa-vulkan-drivers {out.stdout.strip()}" if out.returncode == 0 and out.stdout.strip() else "unknown"


def _machine() -> str:
    import os
    import platform

    return f"{platform.system()} {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}"

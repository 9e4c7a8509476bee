"""The run directory's claims checked against what is on disk, before a run resumes or a report
is drawn: ``run.json`` (the configuration and library versions a run started with), each finished
stage's checkpoint (how many records, how many bytes, the graph's digest) and the files they name.

Nothing here runs a stage; the curriculum manager asks :func:`check_resume` and :func:`inspect`
before it builds a world, and ``pps-report`` asks :func:`inspect` before it draws.
"""
from __future__ import annotations

import hashlib
import json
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


#: The libraries whose versions can change what a run records (simulation, rendering, numerics,
#: perception) or how it is configured and composed.
CORE_DISTRIBUTIONS = ("sapien", "numpy", "scipy", "open3d", "opencv-python-headless", "py_trees",
                      "pluggy", "hydra-core", "omegaconf", "example-robot-data", "joblib", "matplotlib")

#: Top-level config keys that do not change what a run records.
UNRECORDED_KEYS = ("hydra", "look", "parallel", "resume")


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


def _comparable(config: dict) -> dict:
    """A fingerprint without the fields added since at their defaults (``ADDED_BLOCK_DEFAULTS``)."""
    c = json.loads(json.dumps(config))
    for block in ((c.get("scene") or {}).get("blocks") or []):
        for key, default in ADDED_BLOCK_DEFAULTS.items():
            if key in block and block[key] == default:
                del block[key]
    return c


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
                 write: bool = True, overrides: list[str] | None = None) -> None:
    """Write ``run.json`` on the first run; on a resume, refuse what would change finished work.

    Everything outside the curriculum must be as it was.  In the curriculum, every stage that has
    begun must stand where it stood with the same type and params; stages that have not begun may
    change, and stages may be appended (``run.json`` then records the new curriculum, and under
    ``edits`` when, at which commit and with which overrides).  Library
    versions other than those the run started with are refused while stages remain to run, unless
    ``allow_version_change``.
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
    started = json.loads(path.read_text())
    old = started["config"]
    a, b = _comparable(old), _comparable(fp)
    diff = sorted(k for k in set(a) | set(b) if k != "curriculum" and a.get(k) != b.get(k))
    if diff:
        raise ResumeMismatchError(
            f"{run_dir} was started with another configuration (differs in: {', '.join(diff)}); "
            "use another hydra.run.dir or the original overrides")
    old_stages = _recorded_stages(old)
    new_stages = _recorded_stages(fp)
    for k, spec in enumerate(old_stages):
        state = begun(run_dir, spec["name"])
        if state is None:
            continue
        mine = new_stages[k] if k < len(new_stages) else None
        if mine != spec:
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
    if new_stages != old_stages and write:
        changed = [s["name"] for k, s in enumerate(new_stages) if k >= len(old_stages) or old_stages[k] != s]
        log(f"resume: stages not yet begun changed or added: {', '.join(changed) or '(some removed)'}")
        started["config"] = fp
        started.setdefault("edits", []).append({"at": time.strftime("%Y-%m-%d %H:%M:%S"), "commit": _commit(),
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


def inspect(run_dir: Path, names: list[str]) -> list[Damage]:
    """Every finished stage's records against its checkpoint, and the graph against the digest of
    the last finished stage when no later stage has begun (a later one may be rewriting it)."""
    run_dir = Path(run_dir)
    damages: list[Damage] = []
    states = [begun(run_dir, n) for n in names]
    finished = [k for k, s in enumerate(states) if s == "finished"]
    for k in finished:
        name = names[k]
        ckpt = json.loads(checkpoint_path(run_dir, name).read_text())
        claims = ckpt.get("files")
        if not claims:
            continue  # a checkpoint written before these claims were recorded
        later_begun = any(states[k + 1:])
        rec = records_path(run_dir, name)
        size = rec.stat().st_size if rec.exists() else None
        if size != claims["records_bytes"]:
            if size is None:
                what = f"missing; the finished stage wrote {claims['records']} records"
            else:
                n = len(complete_records(rec.read_bytes())[0])
                what = (f"holds {n} complete records in {size} bytes; the finished stage wrote "
                        f"{claims['records']} in {claims['records_bytes']} bytes")
            damages.append(Damage(name, rec, what, repairable=not later_begun and size is not None))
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

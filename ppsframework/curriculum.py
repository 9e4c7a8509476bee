"""The curriculum manager: runs the configured stages in order, records, checkpoints, resumes.

Stages are plugins (``pps_register_stages``) found by type name; the manager never names one.
Run directory layout::

    run.json                 the configuration the run was started with (resume must match)
    records/<stage>.jsonl    one line per trial / babbling step, appended and flushed as it ends
    checkpoints/<stage>.json a finished stage's summary (and what it learned)
    graph.npz                the PPS graph (written by the stage that builds it)
    summary.json, report.md  the figures; ``pps-report RUN_DIR`` rebuilds the report
"""
from __future__ import annotations

import abc
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
from omegaconf import DictConfig, OmegaConf

from ppsframework.body import AgentView, Body
from ppsframework.graph import PPSGraph
from ppsframework.plugins import Plugins
from ppsframework.records import RecordLog, read_records, write_json_atomic
from ppsframework.representation import Perception


class ResumeMismatchError(RuntimeError):
    """The run directory was started with another configuration."""


class Experimenter:
    """The experimenter's hands and eyes: scene set-up and ground truth (evaluation only)."""

    def __init__(self, body: Body):
        self._body = body

    def hold_marker(self, held: bool) -> None:
        self._body.hold_marker(held)

    def reset_arm(self, q=None, aperture: float = 1.0) -> None:
        self._body.reset_arm(q, aperture)

    def place_blocks(self, placement) -> None:
        self._body.place_blocks(placement)

    def random_placements(self, rng, n, n_blocks=None):
        return self._body.random_placements(rng, n, n_blocks)

    def ground_truth(self, with_masks: bool = False):
        return self._body.ground_truth(with_masks)

    def approach_truth(self, q, block: str):
        return self._body.approach_truth(q, block)


class Artifacts:
    """What stages hand to later stages: the graph file and the learned choices."""

    def __init__(self, run_dir: Path):
        self.run_dir = run_dir
        self._graph: PPSGraph | None = None

    @property
    def graph_path(self) -> Path:
        return self.run_dir / "graph.npz"

    @property
    def graph(self) -> PPSGraph:
        if self._graph is None:
            self._graph = PPSGraph.load(self.graph_path)
        return self._graph

    def save_graph(self, graph: PPSGraph) -> None:
        graph.save(self.graph_path)
        self._graph = graph

    def learned(self, stage: str) -> dict:
        return self._checkpoint(stage, "what it learned").get("learned", {})

    def summary(self, stage: str) -> dict:
        return self._checkpoint(stage, "its summary").get("summary", {})

    def _checkpoint(self, stage: str, what: str) -> dict:
        path = self.run_dir / "checkpoints" / f"{stage}.json"
        if not path.exists():
            raise LookupError(f"stage {stage!r} has not finished in {self.run_dir}; {what} is not available")
        return json.loads(path.read_text())


@dataclass
class StageContext:
    """Everything a stage may use.  ``agent`` is the senses boundary; ``world`` is the
    experimenter (set-up and ground truth, for records and evaluation only)."""

    name: str
    index: int
    seed: int
    run_dir: Path
    agent: AgentView
    safety: Callable[[np.ndarray], Any]
    perception: Perception
    plugins: Plugins
    world: Experimenter
    records: RecordLog
    artifacts: Artifacts
    show_progress: bool = False
    workers: int = 1
    """Processes a stage may run independent trials in (``parallel.workers``)."""
    extra: dict = field(default_factory=dict)

    def rng(self, *key: int) -> np.random.Generator:
        """A generator determined by (seed, stage index, *key): the same trial gets the same
        random choices whether the run was interrupted or not."""
        return np.random.default_rng([self.seed, self.index, *[int(k) for k in key]])

    def progress(self, total: int, initial: int = 0):
        from tqdm import tqdm

        return tqdm(total=total, initial=initial, desc=self.name, unit="step",
                    disable=not self.show_progress, dynamic_ncols=True, leave=True)


class Stage(abc.ABC):
    """A curriculum step.  ``run`` continues from ``ctx.records.records`` (the trials already
    finished) and returns the stage's summary figures (with a ``learned`` dict if it learns)."""

    #: False for stages that only summarise finished stages (no body is built for them).
    needs_world = True

    def __init__(self, params: Any):
        self.params = params

    @abc.abstractmethod
    def run(self, ctx: StageContext) -> dict:
        ...

    def report(self, run_dir: Path, name: str, summary: dict, records: list[dict]) -> list[str]:
        """Markdown lines (and figures written into ``run_dir``) for this stage."""
        return []


def _stage_specs(cfg: DictConfig) -> list[dict]:
    cur = cfg.get("curriculum")
    if cur is None or not cur.get("stages"):
        return []
    specs = OmegaConf.to_container(cur.stages, resolve=True)
    seen = set()
    for k, s in enumerate(specs):
        for key in ("name", "type"):
            if not s.get(key):
                raise ValueError(f"curriculum.stages[{k}] has no {key!r}; each stage needs "
                                 "name, type and optional params")
        if s["name"] in seen:
            raise ValueError(f"curriculum.stages[{k}].name {s['name']!r} is used twice; "
                             "stage names must be unique")
        seen.add(s["name"])
    return specs


def _fingerprint(cfg: DictConfig) -> dict:
    c = OmegaConf.to_container(cfg, resolve=True)
    for key in ("hydra", "look", "parallel"):  # none of these changes what a run records
        c.pop(key, None)
    for stage in (c.get("curriculum") or {}).get("stages") or []:
        stage.pop("paper", None)  # the paper's numbers are for the report only
    return c


def check_resume(cfg: DictConfig, run_dir: Path, plugins: Plugins | None = None) -> None:
    """Write ``run.json`` on the first run; afterwards the configuration must match it."""
    path = run_dir / "run.json"
    fp = _fingerprint(cfg)
    if path.exists():
        old = json.loads(path.read_text())["config"]
        if old != fp:
            diff = sorted(k for k in set(old) | set(fp) if old.get(k) != fp.get(k))
            raise ResumeMismatchError(
                f"{run_dir} was started with another configuration (differs in: "
                f"{', '.join(diff)}); use another hydra.run.dir or the original overrides")
    else:
        write_json_atomic(path, {"config": fp, "started": time.strftime("%Y-%m-%d %H:%M:%S"),
                                 "commit": _commit(), "machine": _machine(),
                                 "versions": installed_versions(plugins)})


def _commit() -> str:
    import subprocess

    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                             cwd=Path(__file__).resolve().parent, timeout=5)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, cwd=Path(__file__).resolve().parent, timeout=5).stdout.strip()
        return out.stdout.strip() + ("+changes" if dirty else "") if out.returncode == 0 else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


#: The libraries whose versions can change what a run records (simulation, rendering, numerics,
#: perception) or how it is configured and composed.
CORE_DISTRIBUTIONS = ("sapien", "numpy", "scipy", "open3d", "opencv-python-headless", "py_trees",
                      "pluggy", "hydra-core", "omegaconf", "example-robot-data", "joblib", "matplotlib")


def installed_versions(plugins: Plugins | None = None) -> dict[str, str]:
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


def _machine() -> str:
    import os
    import platform

    return f"{platform.system()} {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}"


def run_curriculum(cfg: DictConfig, run_dir: Path, plugins: Plugins, make_world: Callable,
                   show_progress: bool | None = None, log: Callable[[str], None] = print) -> dict:
    """Run every unfinished stage of ``cfg.curriculum`` into ``run_dir``; return summary.json."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    specs = _stage_specs(cfg)
    check_resume(cfg, run_dir, plugins)
    show = sys.stderr.isatty() if show_progress is None else show_progress
    summary_path = run_dir / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {"stages": {}}
    artifacts = Artifacts(run_dir)
    world = None
    for index, spec in enumerate(specs):
        name = spec["name"]
        ckpt = run_dir / "checkpoints" / f"{name}.json"
        if ckpt.exists():
            summary["stages"][name] = json.loads(ckpt.read_text())["summary"]
            continue
        stage = plugins.create("stage", spec["type"], spec.get("params") or {})
        if world is None and stage.needs_world:
            world = make_world()
        records = RecordLog(run_dir / "records" / f"{name}.jsonl")
        if len(records):
            log(f"[{name}] resuming after {len(records)} finished records")
        body = world.body if stage.needs_world else None
        ctx = StageContext(name, index, int(cfg.seed), run_dir,
                           AgentView(body) if body else None, body.is_safe if body else None,
                           world.perception if body else None, plugins,
                           Experimenter(body) if body else None, records, artifacts, show,
                           workers=int(cfg.get("parallel", {}).get("workers", 1)))
        t0 = time.perf_counter()
        try:
            result = stage.run(ctx)
        finally:
            records.close()
        result = dict(result)
        learned = result.pop("learned", {})
        result.setdefault("seconds", round(time.perf_counter() - t0, 2))
        if learned:
            result["learned"] = learned
        write_json_atomic(ckpt, {"stage": name, "type": spec["type"], "summary": result,
                                 "learned": learned})
        summary["stages"][name] = result
        write_json_atomic(summary_path, summary)
        log(f"[{name}] done: " + ", ".join(f"{k}={v}" for k, v in result.items()
                                           if not isinstance(v, (dict, list))))
    write_json_atomic(summary_path, summary)
    return summary


def stage_reports(run_dir: Path, cfg_stages: list[dict], plugins: Plugins) -> list[str]:
    """Markdown of every finished stage (figures rebuilt from records and the graph)."""
    lines: list[str] = []
    for spec in cfg_stages:
        name = spec["name"]
        ckpt = run_dir / "checkpoints" / f"{name}.json"
        if not ckpt.exists():
            continue
        data = json.loads(ckpt.read_text())
        stage = plugins.create("stage", spec["type"], spec.get("params") or {})
        records = read_records(run_dir / "records" / f"{name}.jsonl")
        lines += stage.report(run_dir, name, data["summary"], records)
    return lines

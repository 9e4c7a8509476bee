"""The curriculum manager: runs the configured stages in order, records, checkpoints, resumes.

Stages are plugins (``pps_register_stages``) found by type name; the manager never names one.
Run directory layout::

    run.json                 the configuration and library versions the run was started with
                             (a resume must match them; stages not yet begun may change)
    records/<stage>.jsonl    one line per trial / babbling step, appended and flushed as it ends
    checkpoints/<stage>.json a finished stage's summary, what it learned, and what its files
                             were (record count and bytes, the graph's digest), checked on resume
    graph.npz                the PPS graph (written by the stage that builds it)
    cache/                   what processes share to save work (the swept-mask index of the
                             graph); made again when missing, safe to delete
    summary.json, report.md  the figures; ``pps-report RUN_DIR`` rebuilds the report
"""
from __future__ import annotations

import abc
import dataclasses
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
from omegaconf import DictConfig, OmegaConf

from ppsframework.artifacts import Artifacts, wire_artifacts, wiring_lines
from ppsframework.body import AgentView, Body
from ppsframework.config import ConfigError, check_streams, round_openers, stage_references, stage_specs
from ppsframework.errors import UnknownPluginError
from ppsframework.plugin_manager import Plugins
from ppsframework.records import RecordLog, read_records, write_json_atomic
from ppsframework.rundir import (  # noqa: F401  (ResumeMismatchError, RunDirectoryError: public here too)
    ResumeMismatchError, RunDirectoryError, check_resume, checkpoint_claims, checkpoint_path, read_run_file,
    records_path, repair_or_refuse, writer, writing)
from ppsframework.rundir import inspect as inspect_run_dir
from ppsframework.representation import Perception


class Experimenter:
    """The experimenter's hands and eyes: scene set-up and ground truth (evaluation only)."""

    def __init__(self, body: Body, scene=None):
        self._body = body
        self._scene = scene  # the run's own scene (use_scene(None) puts it back)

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

    def use_scene(self, scene=None) -> None:
        """Put ``scene``'s objects on the table (None: the run's own scene) if they are not
        there already (``Body.set_scene``)."""
        want = self._scene if scene is None else scene
        if want is not None and getattr(self._body, "scene_cfg", None) != want:
            self._body.set_scene(want)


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
    parallel: Any = None
    """The run's ``parallel`` config (backend and address besides ``workers``)."""
    extra: dict = field(default_factory=dict)
    streams: dict = field(default_factory=dict)
    """The run's placement streams, {name: number} (``placements`` of the config)."""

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
    """The stages of ``cfg.curriculum`` in order (:func:`ppsframework.config.stage_specs`)."""
    return stage_specs(cfg.get("curriculum"))


@dataclass
class PlannedStage:
    """One stage of the curriculum, created and checked before the run does anything."""

    index: int
    name: str
    type: str
    stage: Stage
    wiring: dict = field(default_factory=dict)
    """{params field: (artifact type, the stage it comes from, "wired" or "named")}"""
    round: int = 0
    """The round of practice it belongs to (``round`` of the stage's spec); 0: none."""


def plan_run(cfg: DictConfig, plugins: Plugins) -> list[PlannedStage]:
    """Check the whole run before any work and before anything is written.

    The body and perception are registered names with valid params; every stage is created (its
    params validated: types, ranges, the stage's own checks), and every stage it names
    (``from_stage``, ``*_from``, ...) is an earlier stage of this curriculum.  Errors name the
    stage by position and name, the field, and what is allowed.
    """
    for kind in ("body", "perception"):
        choice = cfg.get(kind)
        if choice is None or not choice.get("name"):
            continue
        try:
            plugins.params_for(kind, choice.name, choice.get("params"))
        except (UnknownPluginError, ConfigError) as exc:
            raise ConfigError(f"{kind}: {exc}") from None
    if cfg.get("scene") is not None:
        from ppsframework.world import scene_from_cfg

        try:
            scene_from_cfg(cfg.scene)
        except (ValueError, TypeError) as exc:
            raise ConfigError(f"scene: {exc}") from None
    streams = dict(cfg.get("placements") or {})
    if len(set(streams.values())) != len(streams):
        raise ConfigError(f"placements = {streams}: two streams share a number, so they would be the same "
                          "placements; allowed: a distinct number for each name")
    if cfg.get("parallel") is not None:
        from ppsframework.config import ParallelConfig, validate_params

        try:
            validate_params(ParallelConfig, cfg.parallel, "parallel")
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
    return plan_stages(_stage_specs(cfg), plugins, streams=streams)


def plan_stages(specs: list[dict], plugins: Plugins, streams: dict | None = None) -> list[PlannedStage]:
    """Each stage of ``specs`` (:func:`ppsframework.config.stage_specs`) created, its params
    validated and its artifacts wired (:func:`wire_artifacts`), every stage it names an earlier
    one; a :class:`ConfigError` names the stage, the field and what is allowed."""
    names = [s["name"] for s in specs]
    planned: list[PlannedStage] = []
    produced: list[tuple[str, tuple[str, ...]]] = []  # (stage, the artifact types its type produces)
    for k, spec in enumerate(specs):
        where = f"curriculum stage {k} {spec['name']!r} (type {spec['type']})"
        try:
            entry = plugins.get("stage", spec["type"])
            params = plugins.params_for("stage", spec["type"], spec.get("params") or {})
        except UnknownPluginError as exc:
            hint = retired_type_hint(spec["type"])
            raise ConfigError(f"{where}: {exc}" + (f" ({hint})" if hint else "")) from None
        except (ValueError, TypeError) as exc:
            raise ConfigError(f"{where}: {exc}") from None
        try:
            check_streams(params, streams, "params")
            params, wiring = wire_artifacts(params, produced)
            stage = entry.obj(params)
        except (UnknownPluginError, ValueError, TypeError) as exc:
            raise ConfigError(f"{where}: {exc}") from None
        for field_name, ref in stage_references(stage.params):
            if ref not in names[:k]:
                earlier = ", ".join(names[:k]) or "none, it is the first stage"
                raise ConfigError(f"{where}: params.{field_name} = {ref!r} names no earlier stage of "
                                  f"this curriculum; allowed: {earlier}")
        planned.append(PlannedStage(k, spec["name"], spec["type"], stage, wiring, int(spec.get("round", 0))))
        produced.append((spec["name"], entry.produces_for(params)))
    return planned


def stage_meanings(specs: list[dict], plugins: Plugins | None) -> list[dict]:
    """What each stage of ``specs`` does: name, type and params as the curriculum validates and
    wires them (:func:`plan_stages`), so a config that spells out a default, or names the producer
    the wiring picks anyway, means the same as one that leaves it out; each spec as written where
    the stages cannot be planned (no plugins given, or a stage type no longer registered)."""
    raw = [{"name": s["name"], "type": s["type"], "params": s.get("params") or {},
            **({"round": s["round"]} if s.get("round") else {})} for s in specs]
    if plugins is None:
        return raw
    try:
        planned = plan_stages([as_current_type(s) for s in specs], plugins)
    except (ConfigError, LookupError, ValueError, TypeError):
        return raw
    out = []
    for p in planned:
        params = dataclasses.asdict(p.stage.params) if dataclasses.is_dataclass(p.stage.params) else {}
        entry = plugins.get("stage", p.type)
        if entry.key:
            params = {entry.key: entry.variant_of(p.stage.params).name, **params}
        out.append({"name": p.name, "type": p.type, "params": params, **({"round": p.round} if p.round else {})})
    return out


#: Stage types that became a way of another (issue 36): old type -> (type, its key, the way, the
#: params renamed).  A run directory begun before resumes (:func:`stage_meanings` reads its stages
#: as the current types), and a config that still names an old type is told the new spelling.
RETIRED_TYPES: dict[str, tuple[str, str, str, dict[str, str]]] = {
    "focused_babble": ("babble", "seeding", "focused", {}),
    "approach_babble": ("babble", "seeding", "approach", {}),
    "measure_jacobians": ("babble", "seeding", "jacobians", {}),
    "reach": ("trials", "skill", "reach", {}),
    "grasp": ("trials", "skill", "grasp", {}),
    "tree": ("trials", "skill", "tree", {}),
    "reach_objects": ("objects", "skill", "reach", {}),
    "grasp_objects": ("objects", "skill", "grasp", {}),
    "practice_objects": ("objects", "skill", "practice", {}),
    "aperture_sweep": ("sweep", "choice", "aperture", {"apertures": "values"}),
    "push_sweep": ("sweep", "choice", "push", {"lengths": "values"}),
    "speed_sweep": ("sweep", "choice", "pace", {"speeds": "values"}),
    "compare_approaches": ("sweep", "choice", "approach", {}),
    "wrist_search": ("sweep", "choice", "wrist", {}),
    "fine_tune": ("sweep", "choice", "fine_tune", {}),
}


def as_current_type(spec: dict) -> dict:
    """``spec`` as the current types spell it: a retired stage type (:data:`RETIRED_TYPES`) as its
    current one, and the wrist examples of ``wrist_from`` and ``extra_examples_from`` (issue 36)
    as the one list ``wrist_from`` gathers."""
    params = dict(spec.get("params") or {})
    if params.get("along_from"):
        params["along"] = True
    if "extra_examples_from" in params or isinstance(params.get("wrist_from"), str):
        first = params.get("wrist_from")
        extra = list(params.pop("extra_examples_from", None) or [])
        params["wrist_from"] = None if first is None and not extra else ([first] if first else []) + extra
    if spec["type"] not in RETIRED_TYPES:
        return {**spec, "params": params}
    new, key, way, renamed = RETIRED_TYPES[spec["type"]]
    params = {renamed.get(k, k): v for k, v in params.items()}
    return {**spec, "type": new, "params": {key: way, **params}}


def retired_type_hint(name: str) -> str:
    """How a retired stage type is written now, or ""."""
    if name not in RETIRED_TYPES:
        return ""
    new, key, way, renamed = RETIRED_TYPES[name]
    moved = "".join(f", params.{a} is params.{b}" for a, b in renamed.items())
    return f"{name!r} is now type: {new} with params.{key}: {way}{moved}"


def validate_run(cfg: DictConfig, run_dir: Path, plugins: Plugins) -> list[str]:
    """What ``pps-run --validate`` checks and says, writing nothing: the whole run as
    :func:`plan_run` checks it, and whether ``run_dir`` can be resumed with this configuration."""
    planned = plan_run(cfg, plugins)
    names = [p.name for p in planned]
    lines = [f"valid: {len(planned)} stages ({', '.join(names)}); body {cfg.body.name}, "
             f"perception {cfg.perception.name}, seed {cfg.seed}"]
    left_out = [n for n in (cfg.curriculum.get("stages") or {}) if n not in names]
    if left_out:
        lines.append(f"curriculum.order leaves out: {', '.join(left_out)} (a stage added to this curriculum "
                     "runs only once curriculum.order names it)")
    lines += wiring_lines(planned)
    run_dir = Path(run_dir)
    who = writer(run_dir)
    if who:
        lines.append(f"{run_dir} is being written now by {who}: a run started there now is refused, "
                     "and what follows is the directory as it stands")
    if not (run_dir / "run.json").exists():
        return lines + [f"{run_dir}: a new run"]
    damages = inspect_run_dir(run_dir, names)
    fatal = [d for d in damages if not d.repairable]
    if fatal:
        raise RunDirectoryError(f"{run_dir} is damaged:\n  " + "\n  ".join(map(str, fatal)))
    done = [n for n in names if checkpoint_path(run_dir, n).exists()]
    resume = cfg.get("resume") or {}
    notes: list[str] = []
    check_resume(cfg, run_dir, plugins, stages_to_run=len(done) < len(names) or bool(damages),
                 meanings=lambda specs: stage_meanings(specs, plugins),
                 allow_version_change=bool(resume.get("allow_version_change", False)),
                 log=notes.append, write=False)
    return lines + notes + [f"{d}; the stage would run again" for d in damages] + [
        f"{run_dir}: resumes after {len(done)} finished stages" + (f" ({done[-1]} last)" if done else "")]


def run_curriculum(cfg: DictConfig, run_dir: Path, plugins: Plugins, make_world: Callable,
                   show_progress: bool | None = None, log: Callable[[str], None] = print,
                   overrides: list[str] | None = None) -> dict:
    """Run every unfinished stage of ``cfg.curriculum`` into ``run_dir``; return summary.json.

    Before anything is written or built: the whole run is checked (:func:`plan_run`), and in an
    existing run directory the configuration, the library versions and every finished stage's
    files are checked against what was recorded (``ppsframework.rundir``).
    """
    run_dir = Path(run_dir)
    planned = plan_run(cfg, plugins)
    resume = cfg.get("resume") or {}
    with writing(run_dir, allow_unlocked=bool(resume.get("allow_unlocked", False)), log=log):
        return _run_planned(cfg, run_dir, planned, plugins, make_world, show_progress, log, overrides)


def _run_planned(cfg, run_dir: Path, planned: list[PlannedStage], plugins: Plugins, make_world, show_progress,
                 log, overrides) -> dict:
    """:func:`run_curriculum` once the run is checked and the run directory is this process's."""
    names = [p.name for p in planned]
    damages = inspect_run_dir(run_dir, names)
    to_run = damages or [p for p in planned if not checkpoint_path(run_dir, p.name).exists()]
    resume = cfg.get("resume") or {}
    check_resume(cfg, run_dir, plugins, stages_to_run=bool(to_run),
                 meanings=lambda specs: stage_meanings(specs, plugins),
                 allow_version_change=bool(resume.get("allow_version_change", False)), log=log,
                 overrides=overrides)
    repair_or_refuse(run_dir, damages, log)
    show = sys.stderr.isatty() if show_progress is None else show_progress
    summary_path = run_dir / "summary.json"
    summary = read_run_file(summary_path, ("stages",)) if summary_path.exists() else {"stages": {}}
    # a stage left out, or whose files were removed by hand, has no figures until it runs again
    names = {step.name for step in planned}
    kept = {k: v for k, v in summary["stages"].items() if k in names and checkpoint_path(run_dir, k).exists()}
    if kept != summary["stages"]:
        summary["stages"] = kept
        write_json_atomic(summary_path, summary)
    artifacts = Artifacts(run_dir)
    world = None
    for step in planned:
        name, stage = step.name, step.stage
        ckpt = checkpoint_path(run_dir, name)
        if ckpt.exists():
            summary["stages"][name] = json.loads(ckpt.read_text())["summary"]
            continue
        why = round_skipped(planned, step, artifacts)
        if why:
            rec = records_path(run_dir, name)
            rec.parent.mkdir(parents=True, exist_ok=True)
            rec.touch()  # no records: the stage's files say so, as a finished stage's do
            write_json_atomic(ckpt, {"stage": name, "type": step.type, "summary": {"skipped": why},
                                     "learned": {}, "files": checkpoint_claims(run_dir, name, 0)})
            summary["stages"][name] = {"skipped": why}
            write_json_atomic(summary_path, summary)
            log(f"[{name}] skipped: {why}")
            continue
        built = 0.0
        if world is None and stage.needs_world:
            t_build = time.perf_counter()
            world = make_world()
            built = time.perf_counter() - t_build  # its cost (the first picture's compile) is this stage's
        records = RecordLog(records_path(run_dir, name), log=lambda m, n=name: log(f"[{n}] {m}"))
        if len(records):
            log(f"[{name}] resuming after {len(records)} finished records")
        body = world.body if stage.needs_world else None
        ctx = StageContext(name, step.index, int(cfg.seed), run_dir,
                           AgentView(body) if body else None, body.is_safe if body else None,
                           world.perception if body else None, plugins,
                           Experimenter(body, getattr(world, "scene", None)) if body else None, records, artifacts, show,
                           workers=int(cfg.get("parallel", {}).get("workers", 1)),
                           parallel=cfg.get("parallel"), streams=dict(cfg.get("placements") or {}))
        t0 = time.perf_counter()
        before = {} if built else dict(getattr(body, "cost", {}))
        try:
            result = stage.run(ctx)
        finally:
            records.close()
        result = dict(result)
        learned = result.pop("learned", {})
        wall = time.perf_counter() - t0
        result.setdefault("seconds", round(wall, 2))
        if learned:
            result["learned"] = learned
        write_json_atomic(ckpt, {"stage": name, "type": step.type, "summary": result, "learned": learned,
                                 "files": checkpoint_claims(run_dir, name, len(records)),
                                 "cost": stage_cost(wall, before, getattr(body, "cost", {}), ctx.workers,
                                                    ctx.extra.get("worker_cost", {}), built)})
        summary["stages"][name] = result
        write_json_atomic(summary_path, summary)
        log(f"[{name}] done: " + ", ".join(f"{k}={v}" for k, v in result.items()
                                           if not isinstance(v, (dict, list))))
    write_json_atomic(summary_path, summary)
    return summary


#: Rounds in a row that grasp no more often than the best before them, after which the practice
#: stops: an 80-trial round's rate is uncertain by about 5 points, so one or two such rounds are as
#: likely noise as a plateau.
ROUNDS_PATIENCE = 3


def round_skipped(planned: list[PlannedStage], step: PlannedStage, artifacts: Artifacts) -> str | None:
    """Why ``step``, a stage of a round of practice, is not run (None: it runs).  A round, once
    begun, runs to its end; the next begins while the rounds improve: it does not once the last
    :data:`ROUNDS_PATIENCE` rounds each grasped no more often than the best round before them,
    by the agent's verdict (each round's first stage's summary ``grasp_rate``; ground truth
    only evaluates)."""
    if not step.round:
        return None
    firsts: dict[int, PlannedStage] = round_openers((p, p.round) for p in planned)
    first = firsts[step.round]
    if first is not step:  # a later stage of the round: it runs if the round began
        return f"round {step.round} was not begun" if artifacts.skipped(first.name) else None
    rates = []
    for r in range(1, step.round):
        if artifacts.skipped(firsts[r].name):
            return f"the practice stopped before round {r}"
        s = artifacts.summary(firsts[r].name)
        if "grasp_rate" not in s:
            raise ConfigError(f"curriculum stage {firsts[r].name!r} opens round {r} but its summary has no "
                              "grasp_rate; a round's first stage must grasp (trials with skill: grasp)")
        rates.append(float(s["grasp_rate"]))
    stale = 0  # the latest rounds that grasped no more often than the best round before them
    for k in range(1, len(rates)):
        stale = stale + 1 if rates[k] <= max(rates[:k]) else 0
    if stale >= ROUNDS_PATIENCE:
        best = max(range(len(rates) - stale), key=lambda k: rates[k])
        tail = range(len(rates) - stale, len(rates))
        return (f"the practice stopped improving: round{'s' if stale > 1 else ''} "
                f"{_listed(str(k + 1) for k in tail)} grasped "
                f"{_listed(f'{rates[k]:.1%}' for k in tail)} of {'their' if stale > 1 else 'its'} trials, "
                f"no more than round {best + 1}'s {rates[best]:.1%} (the agent's verdict)")
    return None


def _listed(items) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def stage_cost(wall: float, before: dict, after: dict, workers: int, worker_cost: dict,
               built: float = 0.0) -> dict:
    """What a stage's work cost (``cost`` of its checkpoint, for benchmarks/bench_run.py): its
    wall seconds and workers, the seconds the run's world took to build before it (``built_s``,
    in the stage that needed it first), and the body's counts and seconds in the run's process
    (``main``) and in its worker processes (``workers_cost``).  Timings only: nothing the agent
    learns."""
    main = {k: v - before.get(k, 0) for k, v in after.items() if v - before.get(k, 0)}
    return {"wall_s": round(wall, 3), "workers": int(workers), "built_s": round(built, 3),
            "main": {k: round(v, 4) for k, v in main.items()},
            "workers_cost": {k: round(v, 4) for k, v in worker_cost.items() if v}}


def stage_reports(run_dir: Path, cfg_stages: list[dict], plugins: Plugins) -> list[str]:
    """Markdown of every finished stage (figures rebuilt from records and the graph)."""
    lines: list[str] = []
    for step in plan_stages(cfg_stages, plugins):
        ckpt = checkpoint_path(run_dir, step.name)
        if not ckpt.exists():
            continue
        data = json.loads(ckpt.read_text())
        if data["summary"].get("skipped"):
            lines += [f"## {step.name}", "", f"Not run: {data['summary']['skipped']}.", ""]
            continue
        records = read_records(records_path(run_dir, step.name))
        lines += step.stage.report(run_dir, step.name, data["summary"], records)
    return lines

"""Structured-config schemas (Hydra 1.3 / OmegaConf) and the validation of plugin parameters.

The top-level schema fixes the shape of ``conf/config.yaml``: a wrong key or a wrong type is an
error that names the field.  A plugin's own parameters are validated against the params dataclass
it registered, with the same kind of error (``body.baxter.params.stiffness: ...``).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import MISSING, DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException


class ConfigError(ValueError):
    """A configuration value is missing, misspelt or of the wrong type."""


@dataclass
class PluginChoice:
    """A plugin chosen by name, with its parameters (validated by the plugin's schema)."""

    name: str = MISSING
    params: dict[str, Any] = field(default_factory=dict)


@dataclass
class BlockSpec:
    """An object standing on the table: colour name, size (x, y, z) in metres, RGB colour in
    [0, 1]; a ``box`` (the default) or an upright ``cylinder`` (size: diameter, diameter,
    height), turned ``yaw_deg`` about the vertical where it is placed."""

    name: str = MISSING
    size: list[float] = field(default_factory=lambda: [0.04, 0.04, 0.10])
    rgb: list[float] = MISSING
    shape: str = "box"
    yaw_deg: float = 0.0

    def __post_init__(self):
        if self.shape not in BLOCK_SHAPES:
            raise ValueError(f"block {self.name!r} shape = {self.shape!r}; allowed: {', '.join(BLOCK_SHAPES)}")
        if len(self.size) != 3 or min(self.size) <= 0:
            raise ValueError(f"block {self.name!r} size = {list(self.size)}; allowed: three lengths > 0 (m)")
        if self.shape == "cylinder" and self.size[0] != self.size[1]:
            raise ValueError(f"block {self.name!r} is a cylinder of size {list(self.size)}; allowed: "
                             "[diameter, diameter, height]")


BLOCK_SHAPES = ("box", "cylinder")


@dataclass
class SceneConfig:
    """Objects placed on the table after the PPS graph is built."""

    blocks: list[BlockSpec] = field(default_factory=list)
    min_separation: float = 0.12
    placement_margin_px: int = 4


@dataclass
class LookConfig:
    """What ``pps-look`` shows: the pose (``rest`` or a list of joint angles), marker, blocks."""

    pose: Any = "rest"
    marker: bool = True
    blocks: bool = True
    aperture: float = 1.0


@dataclass
class StageSpec:
    """One curriculum step: a registered stage type and its parameters, under its name."""

    type: str = MISSING
    params: dict[str, Any] = field(default_factory=dict)
    paper: dict[str, Any] = field(default_factory=dict)
    """The paper's value of some of this stage's summary figures, shown beside the run's."""
    name: str = ""
    """The stage's name is its key in ``curriculum.stages``; given here too, it must agree."""
    round: int = 0
    """(beyond the paper) The round of practice this stage belongs to, 1, 2, ...; 0: none.  The
    rounds run while they improve: the next round does not begin once ``ROUNDS_PATIENCE`` (three)
    rounds in a row have each grasped no more often than the best round before them, by the
    agent's verdict (each round's first stage's ``grasp_rate``, never ground truth); the stages of
    a round not begun are recorded as skipped, with why
    (:func:`ppsframework.curriculum.round_skipped`)."""


@dataclass
class CurriculumConfig:
    """The stages by name, run in the order they are written; ``order``, when given, is the
    stages that run and their order (an experiment file can drop or move a stage with it).
    Override a stage by name: ``curriculum.stages.reach_test.params.trials=80``."""

    stages: dict[str, Any] = field(default_factory=dict)
    """Each value a :class:`StageSpec` (checked by :func:`stage_specs`: left untyped here so that
    ``+curriculum.stages.NAME={type: ..., params: {...}}`` can add a stage from the command line)."""
    order: list[str] = field(default_factory=list)


def stage_specs(curriculum: Any) -> list[dict]:
    """The curriculum's stages in order, each as ``{"name", "type", "params", "paper"}``.

    Reads the configuration as composed (stages by name) and as an older ``run.json`` holds it (a
    list of stages, each with its name).  Errors name the stage and what is wrong.
    """
    if isinstance(curriculum, (DictConfig, ListConfig)):
        curriculum = OmegaConf.to_container(curriculum, resolve=True)
    curriculum = curriculum or {}
    stages = curriculum.get("stages") or {}
    if isinstance(stages, list):  # the older form: a list, each stage with its name
        named, seen = [], set()
        for k, s in enumerate(stages):
            for key in ("name", "type"):
                if not s.get(key):
                    raise ConfigError(f"curriculum.stages[{k}] has no {key!r}; each stage needs "
                                      "name, type and optional params")
            if s["name"] in seen:
                raise ConfigError(f"curriculum.stages[{k}].name {s['name']!r} is used twice; "
                                  "stage names must be unique")
            seen.add(s["name"])
            named.append((s["name"], s))
    else:
        named = []
        allowed = [f.name for f in dataclasses.fields(StageSpec)]
        for name, s in stages.items():
            if not isinstance(s, dict):
                raise ConfigError(f"curriculum.stages.{name} is {s!r}; a stage is a mapping of "
                                  f"{', '.join(allowed)}")
            s = dict(s)
            unknown = sorted(set(s) - set(allowed))
            if unknown:
                raise ConfigError(f"curriculum.stages.{name}: unknown key(s) {', '.join(unknown)}; "
                                  f"allowed: {', '.join(allowed)}")
            if s.get("name") and s["name"] != name:
                raise ConfigError(f"curriculum.stages.{name}.name is {s['name']!r}; a stage's name is "
                                  "its key (leave name out)")
            if not s.get("type"):
                raise ConfigError(f"curriculum.stages.{name} has no type; each stage needs a type "
                                  "(a registered stage) and optional params")
            named.append((name, s))
    order = list(curriculum.get("order") or [])
    if order:
        by_name = dict(named)
        unknown = [n for n in order if n not in by_name]
        twice = sorted({n for n in order if order.count(n) > 1})
        problems = ([f"unknown stages {', '.join(unknown)}"] if unknown else []) + \
                   ([f"stages twice: {', '.join(twice)}"] if twice else [])
        if problems:
            raise ConfigError(f"curriculum.order names {'; '.join(problems)}; allowed: the stages of "
                              f"curriculum.stages ({', '.join(by_name)}), each once")
        named = [(n, by_name[n]) for n in order]
    out = [{"name": name, "type": s["type"], "params": dict(s.get("params") or {}),
            "paper": dict(s.get("paper") or {}), **({"round": s["round"]} if s.get("round") else {})}
           for name, s in named]
    check_rounds(out)
    return out


def check_rounds(specs: list[dict]) -> None:
    """The rounds of practice (``round`` of :class:`StageSpec`) numbered 1, 2, ... in the order the
    stages run, each round's stages one after another."""
    last, previous = 0, 0  # the highest round so far; the round of the stage before
    for s in specs:
        r = s.get("round", 0)
        if not isinstance(r, int) or isinstance(r, bool) or r < 0:
            raise ConfigError(f"curriculum.stages.{s['name']}.round = {r!r}; allowed: 0 (no round) "
                              "or a round number 1, 2, ...")
        if r and r != previous:
            if r != last + 1:
                raise ConfigError(f"curriculum.stages.{s['name']}.round = {r} after round {last or 'none'}; "
                                  f"allowed: {last + 1} (rounds are numbered from 1 in the order they "
                                  "run, a round's stages one after another)")
            last = r
        previous = r


def round_openers(stages) -> dict:
    """Each round of practice and the first of its stages, its opening grasp, from ``stages``:
    (name or stage, round) pairs in the order they run (round 0: none)."""
    firsts: dict = {}
    for stage, r in stages:
        if r:
            firsts.setdefault(r, stage)
    return firsts


PARALLEL_BACKENDS = ("processes", "ray", "dask")


@dataclass
class ParallelConfig:
    workers: int = 2
    """Worker processes for independent trials (the default uses both cores of the reference
    machine; on a cluster, how many trials run at once).  Every placement starts a new physical
    world, so a trial's records do not depend on which process ran it or what ran before: any
    number of workers, on any backend, gives the records of ``workers=1`` bit for bit (tested on
    the tiny curriculum)."""
    backend: str = "processes"
    """Where the trials run, through joblib: ``processes`` (joblib's own worker processes on this
    machine), ``ray`` or ``dask`` (a cluster's workers; ``pip install -e .[cluster]``)."""
    address: str = ""
    """The cluster to use (ray: ``ray://head:10001`` or ``auto``; dask: ``tcp://scheduler:8786``);
    empty: start a local one with ``workers`` worker processes for the run."""

    def __post_init__(self):
        if self.workers < 1:
            raise ValueError(f"parallel.workers = {self.workers}; allowed: >= 1")
        if self.backend not in PARALLEL_BACKENDS:
            raise ValueError(f"parallel.backend = {self.backend!r}; allowed: {', '.join(PARALLEL_BACKENDS)}")
        if self.address and self.backend == "processes":
            raise ValueError(f"parallel.address = {self.address!r} needs parallel.backend ray or dask "
                             "(the processes backend runs on this machine)")


@dataclass
class ResumeConfig:
    allow_version_change: bool = False
    """Resume a run although the installed library versions differ from its run.json's (the
    records of the stages still to run may then differ from an uninterrupted run's)."""
    allow_unlocked: bool = False
    """Write the run directory although its filesystem has no file locks (some NFS set-ups), so
    that a second run into it cannot be refused: make sure yourself that no other run writes there."""


@dataclass
class Config:
    seed: int = 0
    placements: dict[str, int] = field(default_factory=dict)
    """The placement streams, {name: number} (conf/config.yaml)."""
    body: PluginChoice = field(default_factory=PluginChoice)
    perception: PluginChoice = field(default_factory=PluginChoice)
    scene: SceneConfig = field(default_factory=SceneConfig)
    look: LookConfig = field(default_factory=LookConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    parallel: ParallelConfig = field(default_factory=ParallelConfig)
    resume: ResumeConfig = field(default_factory=ResumeConfig)


def curriculum_file(path: Path) -> DictConfig:
    """A curriculum file of ``conf/curriculum/`` as Hydra composes it: the curricula its
    ``defaults`` list names (same group), merged in order, then its own stages (``_self_`` last
    unless placed)."""
    path = Path(path)
    own = OmegaConf.load(path)
    defaults = list(own.pop("defaults", None) or [])
    parts = []
    if "_self_" not in defaults:
        defaults.append("_self_")
    for name in defaults:
        parts.append(own if name == "_self_" else curriculum_file(path.parent / f"{name}.yaml"))
    return OmegaConf.merge(*parts)


def conf_dir() -> Path:
    """The directory of ``config.yaml`` and its groups.

    Installed from a wheel it is ``ppsframework/conf`` (package data); in a checkout, and so in an
    editable install, it is ``conf/`` at the repository's top level.
    """
    here = Path(__file__).resolve().parent
    for candidate in (here / "conf", here.parent / "conf"):
        if (candidate / "config.yaml").is_file():
            return candidate
    raise FileNotFoundError(f"no conf/config.yaml in {here} or {here.parent}: the installation of "
                            "ppsframework is incomplete (reinstall it: pip install ppsframework)")


def register_configs() -> None:
    """Store the schema so ``conf/config.yaml`` can extend it (``defaults: [schema, ...]``)."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    cs.store(name="schema", node=Config)


@dataclass
class Variants:
    """The params schema of a stage type that does one thing several ways (a sweep's ``choice``,
    a babble's ``seeding``): the ``key`` field picks the way, and the rest of the params are that
    way's own dataclass.  Filled as plugins register the ways (:meth:`Registry.add` with
    ``variant=``); ``default`` is the way a stage that leaves the key out gets ("": none, the key
    is required)."""

    key: str
    options: dict[str, type]
    default: str = ""

    def pick(self, values: dict, where: str) -> tuple[str, type]:
        """The way ``values`` name (its key left in ``values``), or a :class:`ConfigError` that
        names the allowed ones."""
        name = values.get(self.key, self.default)
        if name in self.options:
            return name, self.options[name]
        given = f"= {name!r}" if self.key in values else "is required"
        raise ConfigError(f"{where}.params.{self.key} {given}; allowed: {', '.join(self.options)}")


def validate_params(schema: "type | Variants | None", values: Any, where: str) -> Any:
    """Return an instance of ``schema`` built from ``values``; errors name ``where.field``.

    ``schema=None`` means the plugin takes no parameters, so any given value is an error.  A
    :class:`Variants` schema validates the rest of ``values`` against the way its key picks.
    """
    if isinstance(values, DictConfig):
        values = OmegaConf.to_container(values, resolve=True)
    values = dict(values or {})
    if isinstance(schema, Variants):
        name, chosen = schema.pick(values, where)
        values.pop(schema.key, None)
        return validate_params(chosen, values, f"{where}[{schema.key}={name}]")
    if schema is None:
        if values:
            raise ConfigError(f"{where} takes no parameters, got: {', '.join(sorted(values))}")
        return None
    known = {f.name for f in dataclasses.fields(schema)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(f"{where}.params: unknown key(s) {', '.join(unknown)}; "
                          f"allowed: {', '.join(sorted(known))}")
    try:
        merged = OmegaConf.merge(OmegaConf.structured(schema), values)
        obj = OmegaConf.to_object(merged)
    except OmegaConfBaseException as exc:
        key = getattr(exc, "full_key", "") or ""
        raise ConfigError(f"{where}.params.{key}: {exc.msg if hasattr(exc, 'msg') else exc}") from None
    except ValueError as exc:  # the dataclass's own checks (__post_init__), which name the field
        raise ConfigError(f"{where}.params.{exc}") from None
    check_bounds(obj, f"{where}.params")
    return obj


# --- Declared bounds and references of a params dataclass -------------------------------------
# A plugin's params field may carry, in its dataclass metadata, the range it allows
# (``bounded``) or that it names another curriculum stage (``stage_ref``).  validate_params checks
# the range of every field (recursively into nested params, element-wise into lists); the
# curriculum checks, before any work, that a referenced stage is an earlier stage of the run.

def bounded(default: Any = MISSING, *, ge: float | None = None, gt: float | None = None,
            le: float | None = None, lt: float | None = None, default_factory: Any = None):
    """A dataclass field whose value (each element, for a list) must lie in the given range."""
    meta = {"bounds": {k: v for k, v in (("ge", ge), ("gt", gt), ("le", le), ("lt", lt)) if v is not None}}
    if default_factory is not None:
        return field(default_factory=default_factory, metadata=meta)
    return field(default=default, metadata=meta)


def stage_ref(default: Any = "", *, default_factory: Any = None):
    """A dataclass field naming another stage of the curriculum (or a list of them, or a mapping
    whose values name them); "" is none."""
    if default_factory is not None:
        return field(default_factory=default_factory, metadata={"stage_ref": True})
    return field(default=default, metadata={"stage_ref": True})


def placement_stream(default: str = "train"):
    """A params field naming one of the run's placement streams (``placements`` in
    conf/config.yaml); the curriculum checks the name before any work."""
    return field(default=default, metadata={"stream": True})


def check_streams(obj: Any, streams: dict, where: str) -> None:
    """Every ``placement_stream`` field of the dataclass ``obj`` names one of ``streams``."""
    if not dataclasses.is_dataclass(obj) or not streams:
        return
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if f.metadata.get("stream") and value not in streams:
            raise ConfigError(f"{where}.{f.name} = {value!r}; allowed: {', '.join(streams)} (the placement "
                              "streams of conf/config.yaml's placements)")


_RELATION = {"ge": (">=", lambda x, b: x >= b), "gt": (">", lambda x, b: x > b),
             "le": ("<=", lambda x, b: x <= b), "lt": ("<", lambda x, b: x < b)}


def describe_bounds(bounds: dict[str, float]) -> str:
    """A ``bounded`` field's range in words: ``>= 0.0 and <= 1.0``."""
    return " and ".join(f"{_RELATION[k][0]} {b}" for k, b in bounds.items())


def check_bounds(obj: Any, where: str) -> None:
    """Every ``bounded`` field of the dataclass ``obj`` (and of nested ones) within its range."""
    if not dataclasses.is_dataclass(obj):
        return
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            check_bounds(value, f"{where}.{f.name}")
        bounds = f.metadata.get("bounds")
        if not bounds or value is None:
            continue
        for x in value if isinstance(value, (list, tuple)) else [value]:
            if not all(test(x, bounds[k]) for k, (_, test) in _RELATION.items() if k in bounds):
                allowed = describe_bounds(bounds)
                raise ConfigError(f"{where}.{f.name} = {value!r}; allowed: {allowed}"
                                  + (" (each)" if isinstance(value, (list, tuple)) else ""))


def stage_references(obj: Any) -> list[tuple[str, str]]:
    """(field, stage name) of every non-empty ``stage_ref`` field of ``obj`` and nested params."""
    out: list[tuple[str, str]] = []
    if not dataclasses.is_dataclass(obj):
        return out
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        nested = value if isinstance(value, (list, tuple)) else [value]
        for k, item in enumerate(nested):
            if dataclasses.is_dataclass(item):
                at = f"{f.name}.{k}" if nested is value else f.name
                out += [(f"{at}.{name}", v) for name, v in stage_references(item)]
        if f.metadata.get("stage_ref"):
            if isinstance(value, dict):  # {what: stage or [stages]}, e.g. the tree stage's learned_from
                out += [(f"{f.name}.{k}", one) for k, v in value.items()
                        for one in (v if isinstance(v, (list, tuple)) else [v]) if one]
            else:
                out += [(f.name, v) for v in (value if isinstance(value, (list, tuple)) else [value]) if v]
    return out

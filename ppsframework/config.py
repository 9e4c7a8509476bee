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

from omegaconf import MISSING, DictConfig, OmegaConf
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
    """An upright block: colour name, size (x, y, z) in metres, RGB colour in [0, 1]."""

    name: str = MISSING
    size: list[float] = field(default_factory=lambda: [0.04, 0.04, 0.10])
    rgb: list[float] = MISSING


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
    """One curriculum step: a unique name, a registered stage type, and its parameters."""

    name: str = MISSING
    type: str = MISSING
    params: dict[str, Any] = field(default_factory=dict)
    paper: dict[str, Any] = field(default_factory=dict)
    """The paper's value of some of this stage's summary figures, shown beside the run's."""


@dataclass
class CurriculumConfig:
    stages: list[StageSpec] = field(default_factory=list)


@dataclass
class ParallelConfig:
    workers: int = 2
    """Worker processes for independent trials (joblib; the default uses both cores of the
    reference machine).  Every placement starts a new physical world, so a trial's records do
    not depend on which process ran it or what ran before: any number of workers gives the
    records of ``workers=1`` bit for bit (tested on the tiny curriculum)."""


@dataclass
class Config:
    seed: int = 0
    body: PluginChoice = field(default_factory=PluginChoice)
    perception: PluginChoice = field(default_factory=PluginChoice)
    scene: SceneConfig = field(default_factory=SceneConfig)
    look: LookConfig = field(default_factory=LookConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    parallel: ParallelConfig = field(default_factory=ParallelConfig)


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


def validate_params(schema: type | None, values: Any, where: str) -> Any:
    """Return an instance of ``schema`` built from ``values``; errors name ``where.field``.

    ``schema=None`` means the plugin takes no parameters, so any given value is an error.
    """
    if isinstance(values, DictConfig):
        values = OmegaConf.to_container(values, resolve=True)
    values = dict(values or {})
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
        return OmegaConf.to_object(merged)
    except OmegaConfBaseException as exc:
        key = getattr(exc, "full_key", "") or ""
        raise ConfigError(f"{where}.params.{key}: {exc.msg if hasattr(exc, 'msg') else exc}") from None

"""Build the configured body and perception through the plugin manager (by name)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig, OmegaConf

from ppsframework.body import Body
from ppsframework.config import BlockSpec, SceneConfig
from ppsframework.plugin_manager import Plugins, build_plugin_manager
from ppsframework.representation import Perception


@dataclass
class World:
    plugins: Plugins
    body: Body
    perception: Perception
    scene: SceneConfig


def scene_from_cfg(cfg: Any) -> SceneConfig:
    if isinstance(cfg, DictConfig):
        cfg = OmegaConf.to_object(cfg)
    if isinstance(cfg, SceneConfig):
        return cfg
    blocks = [b if isinstance(b, BlockSpec) else BlockSpec(**b) for b in cfg.get("blocks", [])]
    return SceneConfig(blocks=blocks, **{k: v for k, v in cfg.items() if k != "blocks"})


def scene_names() -> list[str]:
    """The scenes of ``conf/scene/``, by name."""
    from ppsframework.config import conf_dir

    return sorted(p.stem for p in (conf_dir() / "scene").glob("*.yaml"))


def load_scene(name: str) -> SceneConfig:
    """The scene ``conf/scene/<name>.yaml``; an unknown name raises ValueError with the known ones."""
    from ppsframework.config import conf_dir

    path = conf_dir() / "scene" / f"{name}.yaml"
    if not path.exists():
        raise ValueError(f"scene {name!r}: no such scene; allowed: {', '.join(scene_names())}")
    return scene_from_cfg(OmegaConf.load(path))


def build_world(cfg: DictConfig, plugins: Plugins | None = None) -> World:
    """The body ``cfg.body.name`` and perception ``cfg.perception.name``, with their params."""
    plugins = plugins or build_plugin_manager()
    scene = scene_from_cfg(cfg.scene)
    body = plugins.create("body", cfg.body.name, cfg.body.params, scene)
    perception = plugins.create("perception", cfg.perception.name, cfg.perception.params, body.info)
    return World(plugins, body, perception, scene)

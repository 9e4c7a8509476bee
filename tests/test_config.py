"""Configuration: every group option composes; wrong keys and types name the field."""
from __future__ import annotations

import pytest
from hydra.errors import ConfigCompositionException

from tests.conftest import CONF, compose

GROUPS = ("body", "perception", "scene")


def _options(group):
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


@pytest.mark.parametrize("group,option", [(g, o) for g in GROUPS for o in _options(g)])
def test_every_group_option_composes(group, option):
    cfg = compose([f"{group}={option}"])
    assert cfg[group] is not None
    if group in ("body", "perception"):
        assert cfg[group].name == option


def test_every_group_has_options():
    for g in GROUPS:
        assert _options(g), g


def _message(exc):
    return f"{exc} {exc.__cause__}"


def test_unknown_top_level_key_names_it():
    with pytest.raises(ConfigCompositionException) as err:
        compose(["sede=3"])
    assert "sede" in _message(err.value)


def test_unknown_nested_key_names_it():
    with pytest.raises(ConfigCompositionException) as err:
        compose(["scene.min_seperation=0.1"])
    assert "min_seperation" in _message(err.value)


def test_wrong_type_names_the_field():
    with pytest.raises(ConfigCompositionException) as err:
        compose(["seed=abc"])
    assert "seed" in _message(err.value) and "abc" in _message(err.value)


def test_block_spec_needs_rgb():
    with pytest.raises(Exception, match="rgb"):
        from omegaconf import OmegaConf

        from ppsframework.config import BlockSpec

        OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(BlockSpec), {"name": "x"}))


def test_body_params_validated_by_plugin_schema():
    from ppsframework.config import ConfigError
    from ppsframework.plugins import build_plugin_manager

    plugins = build_plugin_manager()
    with pytest.raises(ConfigError, match=r"body\.baxter\.params: unknown key\(s\) stifness"):
        plugins.params_for("body", "baxter", {"stifness": 3})
    with pytest.raises(ConfigError, match=r"body\.baxter\.params\.stiffness"):
        plugins.params_for("body", "baxter", {"stiffness": "hard"})

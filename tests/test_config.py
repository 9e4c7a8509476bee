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
    from ppsframework.plugin_manager import build_plugin_manager

    plugins = build_plugin_manager()
    with pytest.raises(ConfigError, match=r"body\.baxter\.params: unknown key\(s\) stifness"):
        plugins.params_for("body", "baxter", {"stifness": 3})
    with pytest.raises(ConfigError, match=r"body\.baxter\.params\.stiffness"):
        plugins.params_for("body", "baxter", {"stiffness": "hard"})


@pytest.mark.parametrize("body", ["baxter", "panda"])
@pytest.mark.parametrize("values, message", [
    ({"speed_scale": 1.5}, r"speed_scale = 1.5; allowed: > 0.0 and <= 1.0"),
    ({"picture_cache": -1}, r"picture_cache = -1; allowed: >= 0"),
    ({"shader": "fancy"}, r"shader = 'fancy'; allowed: minimal, default"),
    ({"rest_q": [0.0, 0.0]}, r"rest_q has 2 values; allowed: one per arm joint \(7\)"),
    ({"camera_eye": [0.0, 1.0]}, r"camera_eye = \[0.0, 1.0\]; allowed: 3 values"),
    ({"depth_range": [2.0, 1.0]}, r"depth_range = \[2.0, 1.0\]; allowed: \[near, far\] with near < far"),
])
def test_an_arm_bodys_bad_params_are_refused_naming_the_field(body, values, message):
    """Every arm body's parameters are checked when the config is (before any work): the error
    names the body, the field and what is allowed."""
    from ppsframework.config import ConfigError
    from ppsframework.plugin_manager import build_plugin_manager

    with pytest.raises(ConfigError, match=rf"body\.{body}\.params\.{message}"):
        build_plugin_manager().params_for("body", body, values)

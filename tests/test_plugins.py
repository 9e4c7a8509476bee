"""The plugin core: registration by name, duplicates and unknown names, entry points."""
from __future__ import annotations

from dataclasses import dataclass

import pluggy
import pytest

from ppsframework import hookspecs
from ppsframework.config import ConfigError
from ppsframework.errors import DuplicatePluginError, UnknownPluginError
from ppsframework.hookspecs import hookimpl
from ppsframework.plugins import KINDS, Registry, build_plugin_manager, describe


@dataclass
class ToyParams:
    size: int = 3


class ToyPlugin:
    @hookimpl
    def pps_register_bodies(self, registry):
        registry.add("toy_body", lambda params, scene=None: ("toy", params.size), params=ToyParams)

    @hookimpl
    def pps_register_perception(self, registry):
        registry.add("toy_eyes", lambda params, info=None: "eyes")

    @hookimpl
    def pps_register_features(self, registry):
        registry.add("toy_feature", lambda graph, situation, k=None: [k])

    @hookimpl
    def pps_register_stages(self, registry):
        registry.add("toy_stage", lambda params: "stage")


def test_inline_plugin_is_found_by_name_in_every_kind():
    plugins = build_plugin_manager([ToyPlugin()], entry_points=False)
    assert plugins.get("body", "toy_body").plugin
    assert plugins.create("body", "toy_body", {"size": 5}) == ("toy", 5)
    assert plugins.create("perception", "toy_eyes") == "eyes"
    assert plugins.get("feature", "toy_feature").obj(None, None, k=2) == [2]
    assert plugins.create("stage", "toy_stage") == "stage"


def test_every_hook_has_a_kind_and_is_exercised_here():
    specs = {name for name in dir(hookspecs) if name.startswith("pps_")}
    exercised = {name for name in dir(ToyPlugin) if name.startswith("pps_")}
    assert specs == exercised
    assert len(specs) == len(KINDS)


def test_duplicate_name_is_rejected_with_both_sources():
    class Again:
        @hookimpl
        def pps_register_bodies(self, registry):
            registry.add("toy_body", lambda params, scene=None: None)

    with pytest.raises(DuplicatePluginError, match="toy_body.*already registered"):
        build_plugin_manager([ToyPlugin(), Again()], entry_points=False)


def test_unknown_name_lists_registered_names():
    plugins = build_plugin_manager([ToyPlugin()], entry_points=False)
    with pytest.raises(UnknownPluginError) as err:
        plugins.get("body", "nonesuch")
    assert "nonesuch" in str(err.value) and "toy_body" in str(err.value)
    with pytest.raises(ValueError, match="allowed: body, perception, feature, stage"):
        plugins.get("bodies", "toy_body")


def test_misspelt_hook_fails_loudly():
    class Misspelt:
        @hookimpl
        def pps_register_bodys(self, registry):  # noqa: D401 - deliberately wrong
            pass

    with pytest.raises(pluggy.PluginValidationError):
        build_plugin_manager([Misspelt()], entry_points=False)


def test_params_are_validated_by_the_plugin_schema():
    plugins = build_plugin_manager([ToyPlugin()], entry_points=False)
    with pytest.raises(ConfigError, match=r"body\.toy_body\.params: unknown key\(s\) sise; allowed: size"):
        plugins.create("body", "toy_body", {"sise": 5})
    with pytest.raises(ConfigError, match=r"body\.toy_body\.params\.size"):
        plugins.create("body", "toy_body", {"size": "big"})
    with pytest.raises(ConfigError, match="takes no parameters"):
        plugins.create("perception", "toy_eyes", {"x": 1})


def test_registry_validates_what_it_is_given():
    reg = Registry("feature")
    with pytest.raises(ValueError, match="non-empty string"):
        reg.add("", lambda: None)
    with pytest.raises(TypeError, match="must be callable"):
        reg.add("x", 3)
    with pytest.raises(TypeError, match="dataclass"):
        reg.add("y", lambda: None, params=dict)


def test_builtin_plugins_come_from_entry_points_with_their_distribution():
    plugins = build_plugin_manager()
    assert "baxter" in plugins.registry("body")
    assert "color" in plugins.registry("perception")
    entry = plugins.get("body", "baxter")
    assert entry.distribution.startswith("ppsframework ")
    text = describe(plugins)
    assert "body (" in text and "baxter" in text and "ppsframework" in text


def test_plugin_manager_uses_project_name():
    plugins = build_plugin_manager(entry_points=False)
    assert plugins.pm.project_name == hookspecs.PROJECT == "ppsframework"

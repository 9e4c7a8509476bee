"""The plugin core: registration by name, duplicates and unknown names, entry points."""
from __future__ import annotations

from dataclasses import dataclass

import pluggy
import py_trees
import pytest

from ppsframework.actions.behaviours import Leaf

from ppsframework import hookspecs
from ppsframework.config import ConfigError
from ppsframework.errors import DuplicatePluginError, UnknownPluginError
from ppsframework.hookspecs import hookimpl
from ppsframework.plugin_manager import KINDS, Registry, build_plugin_manager, describe


@dataclass
class ToyParams:
    size: int = 3


class ToyFeature:
    kind = "centre"

    def __call__(self, graph, situation, k=None):
        return [k]


class ToyLeaf(Leaf):
    def update(self):
        return py_trees.common.Status.SUCCESS


class ToyPlugin:
    @hookimpl
    def pps_register_bodies(self, registry):
        registry.add("toy_body", lambda params, scene=None: ("toy", params.size), params=ToyParams)

    @hookimpl
    def pps_register_perception(self, registry):
        registry.add("toy_eyes", lambda params, info=None: "eyes")

    @hookimpl
    def pps_register_features(self, registry):
        registry.add("toy_feature", ToyFeature())

    @hookimpl
    def pps_register_stages(self, registry):
        registry.add("toy_stage", lambda params: "stage")

    @hookimpl
    def pps_register_leaves(self, registry):
        registry.add("ToyLeaf", ToyLeaf)


def test_inline_plugin_is_found_by_name_in_every_kind():
    plugins = build_plugin_manager([ToyPlugin()], entry_points=False)
    assert plugins.get("body", "toy_body").plugin
    assert plugins.create("body", "toy_body", {"size": 5}) == ("toy", 5)
    assert plugins.create("perception", "toy_eyes") == "eyes"
    assert plugins.get("feature", "toy_feature").obj(None, None, k=2) == [2]
    assert plugins.create("stage", "toy_stage") == "stage"
    assert plugins.get("leaf", "ToyLeaf").obj("a leaf").name == "a leaf"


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


def _hook_doc_signature(kind):
    """The argument list a hook's docstring gives for ``factory(...)`` (``__call__(...)`` for a
    feature) and the class it says the call returns."""
    import re

    from ppsframework.plugin_manager import _HOOK_OF_KIND

    hook = getattr(hookspecs, _HOOK_OF_KIND[kind])
    doc = " ".join(hook.__doc__.split())
    call = re.search(r"``(?:factory|__call__)\(([^)]*)\)``", doc).group(1)
    returns = re.search(r"returns (?:an object implementing |a |an )?:class:`~?([\w.]+)`", doc).group(1)
    return tuple(a.strip() for a in call.split(",")), returns


@pytest.mark.parametrize("kind", KINDS)
def test_hook_docstrings_state_the_contract_the_code_keeps(kind):
    import importlib

    from ppsframework.registry import CONTRACTS

    args, returns = _hook_doc_signature(kind)
    assert (args, returns) == CONTRACTS[kind]
    module, _, name = returns.rpartition(".")
    assert hasattr(importlib.import_module(module), name), f"{returns} does not exist"


def test_the_framework_calls_each_kind_as_documented(tmp_path):
    """Spies registered for every kind are called by the framework's own call sites with the
    documented arguments, of the documented types."""
    from ppsframework.body import BodyInfo
    from ppsframework.config import SceneConfig
    from ppsframework.registry import CONTRACTS
    from ppsframework.world import build_world
    from tests.conftest import compose

    calls = {}

    def spy(kind, result):
        def factory(*args):
            calls[kind] = args
            return result
        return factory

    class Info:
        info = BodyInfo("spy", ("j",), __import__("numpy").array([[-1.0, 1.0]]), __import__("numpy").zeros(1),
                        (4, 3))

    class Spies:
        @hookimpl
        def pps_register_bodies(self, registry):
            registry.add("spy", spy("body", Info()))

        @hookimpl
        def pps_register_perception(self, registry):
            registry.add("spy", spy("perception", "eyes"))

    plugins = build_plugin_manager([Spies()], entry_points=True)
    from ppsframework.config import PluginChoice

    cfg = compose()
    cfg.body = PluginChoice("spy", {})
    cfg.perception = PluginChoice("spy", {})
    build_world(cfg, plugins)
    assert len(calls["body"]) == len(CONTRACTS["body"][0]) and isinstance(calls["body"][1], SceneConfig)
    assert len(calls["perception"]) == len(CONTRACTS["perception"][0])
    assert isinstance(calls["perception"][1], BodyInfo)
    stage = plugins.create("stage", "babble", {})
    assert stage.params.nodes > 0  # a stage factory gets exactly (params,)


def test_registration_holds_plugins_to_the_contract_naming_plugin_and_distribution():
    class BadKind:
        kind = "centr"

        def __call__(self, graph, situation):
            return []

    class Bad:
        @hookimpl
        def pps_register_features(self, registry):
            registry.add("f_typo", BadKind())

    with pytest.raises(ValueError, match=r"feature 'f_typo' of plugin 'bad_plugin' \(\(not installed\)\): "
                                         r"kind 'centr' is not a feature kind; allowed: intersection, centre"):
        pm_plugins = pluggy.PluginManager(hookspecs.PROJECT)
        pm_plugins.add_hookspecs(hookspecs)
        pm_plugins.register(Bad(), name="bad_plugin")
        from ppsframework.plugin_manager import Plugins

        Plugins(pm_plugins)

    class NoScene:
        @hookimpl
        def pps_register_bodies(self, registry):
            registry.add("lonely", lambda params: None)

    with pytest.raises(TypeError, match=r"body 'lonely' of plugin .*: a body is called as \(params, scene\) "
                                        r"and returns ppsframework.body.Body; its signature \(params\)"):
        build_plugin_manager([NoScene()], entry_points=False)

    class PlainBehaviour(py_trees.behaviour.Behaviour):
        pass

    class NotALeaf:
        @hookimpl
        def pps_register_leaves(self, registry):
            registry.add("Plain", PlainBehaviour)

    with pytest.raises(TypeError, match=r"leaf 'Plain' of plugin .*: a leaf is a class deriving "
                                        r"ppsframework.actions.behaviours.Leaf"):
        build_plugin_manager([NotALeaf()], entry_points=False)


def test_registry_validates_what_it_is_given():
    reg = Registry("stage")
    with pytest.raises(ValueError, match="non-empty string"):
        reg.add("", lambda params: None)
    with pytest.raises(TypeError, match="must be callable"):
        reg.add("x", 3)
    with pytest.raises(TypeError, match="dataclass"):
        reg.add("y", lambda params: None, params=dict)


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


@dataclass
class WiggleParams:
    amplitude: float = 0.1


@dataclass
class OtherWiggleParams:
    amplitude: float = 0.2


class WigglePlugin:
    """A plugin that adds a way of its own to a built-in stage type."""

    @hookimpl
    def pps_register_stages(self, registry):
        registry.add("sweep", lambda params: ("wiggle", params.amplitude), params=WiggleParams,
                     produces=("aperture",), variant=("choice", "wiggle"), doc="Wiggle the fingers.")


def test_a_plugin_adds_a_way_to_a_built_in_type_and_the_key_picks_it():
    plugins = build_plugin_manager([WigglePlugin()])
    entry = plugins.get("stage", "sweep")
    assert entry.key == "choice" and "wiggle" in entry.variants and "aperture" in entry.variants
    assert entry.variants["wiggle"].plugin != entry.variants["aperture"].plugin
    assert plugins.create("stage", "sweep", {"choice": "wiggle", "amplitude": 0.5}) == ("wiggle", 0.5)
    assert entry.produces_for(WiggleParams()) == ("aperture",)
    with pytest.raises(ConfigError, match=r"stage\.sweep\.params\.choice = 'wigle'; allowed: .*wiggle"):
        plugins.create("stage", "sweep", {"choice": "wigle"})
    with pytest.raises(ConfigError, match=r"stage\.sweep\.params\.choice is required; allowed: "):
        plugins.create("stage", "sweep", {"amplitude": 0.5})
    with pytest.raises(ConfigError, match=r"stage\.sweep\[choice=wiggle\]\.params: unknown key\(s\) values"):
        plugins.create("stage", "sweep", {"choice": "wiggle", "values": [1]})
    assert plugins.params_for("stage", "babble", {}).__class__.__name__ == "BabbleParams", "babble's default way"
    listing = describe(plugins)
    assert "  sweep                  choice: " in listing and "    choice=wiggle" in listing and "Wiggle the fingers." in listing


def test_a_way_is_registered_once_with_its_own_params_and_one_key():
    reg = Registry("stage")
    reg.add("move", lambda params: 1, params=WiggleParams, variant=("how", "a"), default=True)
    with pytest.raises(DuplicatePluginError, match=r"stage 'move' how 'a' is already registered"):
        reg.add("move", lambda params: 2, params=OtherWiggleParams, variant=("how", "a"))
    with pytest.raises(DuplicatePluginError, match=r"its variants are picked by 'how'"):
        reg.add("move", lambda params: 2, params=OtherWiggleParams, variant=("way", "b"))
    with pytest.raises(ValueError, match=r"its params WiggleParams are another variant's"):
        reg.add("move", lambda params: 2, params=WiggleParams, variant=("how", "b"))
    with pytest.raises(DuplicatePluginError, match=r"'a' is already its default how"):
        reg.add("move", lambda params: 2, params=OtherWiggleParams, variant=("how", "b"), default=True)
    with pytest.raises(DuplicatePluginError, match=r"it is a type of one way"):
        reg.add("plain", lambda params: 1, params=WiggleParams)
        reg.add("plain", lambda params: 2, params=OtherWiggleParams, variant=("how", "b"))
    with pytest.raises(ValueError, match=r"produces_when 'speed': 'fast' must name an artifact it produces"):
        reg.add("other", lambda params: 1, params=WiggleParams, produces=("aperture",), produces_when={"speed": "fast"})
    with pytest.raises(ValueError, match=r"only a stage type has variants"):
        Registry("body").add("b", lambda params, scene: 1, params=WiggleParams, variant=("how", "a"))


def test_an_artifact_produced_while_a_field_is_true():
    plugins = build_plugin_manager()
    entry = plugins.get("stage", "trials")
    grasp = plugins.params_for("stage", "trials", {"skill": "grasp"})
    assert entry.produces_for(grasp) == ("grasp_trials",)
    shared = plugins.params_for("stage", "trials", {"skill": "grasp", "share_examples": True})
    assert entry.produces_for(shared) == ("grasp_trials", "wrist_examples")
    with pytest.raises(ValueError, match=r"stage\.sweep\[choice=wrist\]\.params: unknown key\(s\) share_examples"):
        plugins.create("stage", "sweep", {"choice": "wrist", "from_stage": "grasp_cosine", "share_examples": True})

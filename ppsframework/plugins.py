"""The one place the plugin manager is built, and the registries it fills.

Order: the core's own built-in plugin modules (:data:`BUILTIN_PLUGINS`), then any plugins passed
explicitly (tests, embedding applications), then every module declared under the entry-point group
``ppsframework`` (the built-in bodies, perception, features and stages of this repository are
declared there exactly as a third party's would be), then ``check_pending()`` so a misspelt hook
fails loudly.
"""
from __future__ import annotations

from typing import Any, Iterable

import pluggy

from ppsframework import hookspecs
from ppsframework.registry import KINDS, Entry, Registry  # noqa: F401  (public here too)

_HOOK_OF_KIND = {
    "body": "pps_register_bodies",
    "perception": "pps_register_perception",
    "feature": "pps_register_features",
    "stage": "pps_register_stages",
}

#: Plugin modules that belong to the core itself (none yet: every concrete body, backend, feature
#: and stage is a plugin declared through entry points).
BUILTIN_PLUGINS: tuple[object, ...] = ()


class Plugins:
    """The plugin manager and one registry per kind, filled by calling each hook implementation."""

    def __init__(self, pm: pluggy.PluginManager):
        self.pm = pm
        self.registries = {kind: Registry(kind) for kind in KINDS}
        dists = {id(plugin): dist for plugin, dist in pm.list_plugin_distinfo()}
        for kind, hook_name in _HOOK_OF_KIND.items():
            registry = self.registries[kind]
            # Call implementations one by one so every entry knows which plugin made it.
            for impl in reversed(getattr(pm.hook, hook_name).get_hookimpls()):
                dist = dists.get(id(impl.plugin))
                dist_name = f"{dist.project_name} {dist.version}" if dist is not None else "(not installed)"
                registry._source = (impl.plugin_name, dist_name)
                impl.function(registry=registry)
            registry._source = ("?", "?")

    def registry(self, kind: str) -> Registry:
        if kind not in self.registries:
            raise ValueError(f"unknown plugin kind {kind!r}; allowed: {', '.join(KINDS)}")
        return self.registries[kind]

    def get(self, kind: str, name: str) -> Entry:
        return self.registry(kind).get(name)

    def params_for(self, kind: str, name: str, values: dict | None) -> Any:
        """Validate ``values`` against the entry's params dataclass; errors name the field."""
        from ppsframework.config import validate_params

        entry = self.get(kind, name)
        return validate_params(entry.params, values or {}, f"{kind}.{name}")

    def create(self, kind: str, name: str, values: dict | None = None, *args: Any) -> Any:
        """Instantiate the plugin ``name`` of ``kind`` with validated params."""
        entry = self.get(kind, name)
        params = self.params_for(kind, name, values)
        return entry.obj(params, *args)


def build_plugin_manager(extra: Iterable[object] = (), *, entry_points: bool = True) -> Plugins:
    """Build the plugin manager: built-ins, then ``extra``, then entry points, then check."""
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    for plugin in (*BUILTIN_PLUGINS, *extra):
        pm.register(plugin)
    if entry_points:
        pm.load_setuptools_entrypoints(hookspecs.ENTRY_POINT_GROUP)
    pm.check_pending()
    return Plugins(pm)


def describe(plugins: Plugins) -> str:
    """Every registered plugin by kind, with the distribution it came from (for ``pps-plugins``)."""
    lines = []
    for kind in KINDS:
        reg = plugins.registry(kind)
        lines.append(f"{kind} ({len(reg)}):")
        for e in reg.entries():
            lines.append(f"  {e.name:<22} {e.distribution:<26} [{e.plugin}] {e.doc}")
    return "\n".join(lines)



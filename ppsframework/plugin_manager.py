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
from ppsframework.errors import UnknownPluginError
from ppsframework.registry import KINDS, Entry, Registry  # noqa: F401  (public here too)

_HOOK_OF_KIND = {
    "body": "pps_register_bodies",
    "perception": "pps_register_perception",
    "feature": "pps_register_features",
    "stage": "pps_register_stages",
    "leaf": "pps_register_leaves",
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
            # One plugin at a time (a hook caller without the others), so every entry knows which
            # plugin and distribution made it.
            for impl in reversed(getattr(pm.hook, hook_name).get_hookimpls()):
                dist = dists.get(id(impl.plugin))
                dist_name = f"{dist.project_name} {dist.version}" if dist is not None else "(not installed)"
                others = [p for p in pm.get_plugins() if p is not impl.plugin]
                pm.subset_hook_caller(hook_name, remove_plugins=others)(
                    registry=registry.scoped(impl.plugin_name, dist_name))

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
            if e.key:  # a type of several ways: each way, from whichever plugin added it
                lines.append(f"  {e.name:<22} {e.key}: {' | '.join(e.variants)}")
                for v in e.variants.values():
                    lines.append(f"    {e.key}={v.name:<15} {v.distribution:<26} [{v.plugin}] {v.doc}")
                continue
            lines.append(f"  {e.name:<22} {e.distribution:<26} [{e.plugin}] {e.doc}")
    return "\n".join(lines)




def field_docs(schema: type) -> dict[str, str]:
    """The attribute docstrings of a params dataclass (the string under each field), base classes
    first, so a field redefined in a subclass gets the subclass's words."""
    import ast
    import inspect
    import textwrap

    docs: dict[str, str] = {}
    for cls in reversed(schema.__mro__[:-1]):
        try:
            body = ast.parse(textwrap.dedent(inspect.getsource(cls))).body[0].body
        except (OSError, TypeError, IndexError):
            continue
        for node, after in zip(body, body[1:]):
            if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                    and isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant)
                    and isinstance(after.value.value, str)):
                docs[node.target.id] = " ".join(after.value.value.split())
    return docs


def describe_plugin(plugins: Plugins, name: str) -> str:
    """``pps-plugins NAME``: each plugin of that name, with its parameters (type, default, what is
    allowed, doc), as ``--help`` shows a command's options; a stage type of several ways, each
    way with its own."""
    entries = [plugins.registry(kind).get(name) for kind in KINDS if name in plugins.registry(kind)]
    if not entries:
        known = sorted({n for kind in KINDS for n in plugins.registry(kind).names()})
        raise UnknownPluginError("plugin", name, known)
    lines = []
    for top in entries:
        if not top.key:
            lines += _describe_entry(e=top, title=f"{top.kind} {top.name}")
            continue
        default = top.params.default
        lines += [f"{top.kind} {top.name}: {len(top.variants)} ways, picked by params.{top.key} = "
                  f"{' | '.join(top.variants)}" + (f" (left out: {default})" if default else " (required)"), ""]
        for v in top.variants.values():
            lines += _describe_entry(e=v, title=f"{top.kind} {top.name} {top.key}={v.name}")
    return "\n".join(lines).rstrip()


def _describe_entry(e: Entry, title: str) -> list[str]:
    """One plugin, or one way of a stage type, for :func:`describe_plugin`."""
    import dataclasses

    from ppsframework.config import describe_bounds

    lines = [f"{title}: {e.doc}", f"  from plugin {e.plugin!r} ({e.distribution})"]
    if callable(getattr(e.obj, "describe", None)):  # a leaf says its own ports and blackboard keys
        return lines + [*e.obj.describe(), ""]
    if e.params is None:
        return lines + ["  parameters: none", ""]
    docs = field_docs(e.params)
    if e.kind == "stage":
        consumes = sorted({f.metadata["artifact"] for f in dataclasses.fields(e.params) if f.metadata.get("artifact")})
        made = [a + (f" (while {e.produces_when[a]})" if a in e.produces_when else "") for a in e.produces]
        lines += [f"  produces: {', '.join(made) or 'no artifact'}",
                  f"  consumes: {', '.join(consumes) or 'no artifact'} (each from the latest earlier stage "
                  "that produces it, unless its *_from names one)"]
    where = {"stage": "a curriculum stage's params.NAME"}.get(e.kind, f"{e.kind}.params.NAME")
    lines.append(f"  parameters ({e.params.__name__}; set as {where}):")
    for f in dataclasses.fields(e.params):
        if f.default is not dataclasses.MISSING:
            default = repr(f.default)
        elif f.default_factory is not dataclasses.MISSING:
            default = repr(f.default_factory())
        else:
            default = "(required)"
        kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
        allowed = []
        if f.metadata.get("bounds"):
            allowed.append(describe_bounds(f.metadata["bounds"]))
        if f.metadata.get("artifact") and f.metadata.get("gather"):
            when = f" while {f.metadata['when']} is true" if f.metadata["when"] else ""
            allowed.append(f"None: every earlier stage producing {f.metadata['artifact']}{when}, in order; "
                           "a list of earlier stages; or [] for none")
        elif f.metadata.get("artifact"):
            when = f" while {f.metadata['when']} is true" if f.metadata["when"] else ""
            allowed.append(f"None: the latest earlier stage producing {f.metadata['artifact']}{when}; "
                           "the name of an earlier stage that produces one; or '' for none")
        elif f.metadata.get("stage_ref"):
            allowed.append("the name of an earlier stage" + ("" if default not in ("''", '""') else ", or '' for none"))
        lines.append(f"    {f.name}: {kind} = {default}" + (f"   [allowed: {'; '.join(allowed)}]" if allowed else ""))
        if f.name in docs:
            lines.append(f"        {docs[f.name]}")
    return lines + [""]

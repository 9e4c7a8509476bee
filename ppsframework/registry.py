"""Named plugins of one kind, as the registration hooks fill them (:class:`Registry`), and one
registered plugin (:class:`Entry`).  The hook specifications and the plugin manager both use it."""
from __future__ import annotations

import dataclasses
import inspect
from dataclasses import dataclass
from typing import Any

from ppsframework.errors import DuplicatePluginError, UnknownPluginError

KINDS = ("body", "perception", "feature", "stage", "leaf")

#: The documented contract of each kind: the positional arguments the framework calls a
#: registered object with, and what the call returns.  The hook docstrings state the same (a test
#: holds them to it), registration checks a factory's signature against it, and the framework's
#: call sites pass exactly these.
CONTRACTS: dict[str, tuple[tuple[str, ...], str]] = {
    "body": (("params", "scene"), "ppsframework.body.Body"),
    "perception": (("params", "body_info"), "ppsframework.representation.Perception"),
    "feature": (("graph", "situation"), "numpy.ndarray"),
    "stage": (("params",), "ppsframework.curriculum.Stage"),
    "leaf": (("name",), "py_trees.behaviour.Behaviour"),
}


@dataclass(frozen=True)
class Entry:
    """One registered plugin: its name, the object (factory or feature), its params schema and
    where it came from (plugin name and distribution)."""

    kind: str
    name: str
    obj: Any
    params: type | None
    plugin: str
    distribution: str
    doc: str = ""
    produces: tuple[str, ...] = ()
    """(stages) The artifact types the stage learns, which later stages' ``artifact_ref`` fields
    are wired to (:func:`ppsframework.config.artifact_ref`)."""


class Registry:
    """Named plugins of one kind.  ``add`` validates; ``get`` names the known ones on a miss.

    A hook implementation is handed :meth:`scoped` view of it, which records which plugin (and
    distribution) registered each entry; ``Registry.add`` itself registers as "(direct)".
    """

    def __init__(self, kind: str):
        if kind not in KINDS:
            raise ValueError(f"unknown plugin kind {kind!r}; allowed: {', '.join(KINDS)}")
        self.kind = kind
        self._entries: dict[str, Entry] = {}

    def scoped(self, plugin: str, distribution: str) -> "ScopedRegistry":
        """The view one plugin registers through: every entry it adds names it as its source."""
        return ScopedRegistry(self, plugin, distribution)

    def add(self, name: str, obj: Any, *, params: type | None = None, doc: str = "",
            produces: tuple[str, ...] = (),
            _source: tuple[str, str] = ("(direct)", "(not installed)")) -> None:
        """Register ``obj`` under ``name``.  ``params``, when given, must be a dataclass type; a
        factory must take the kind's documented arguments (:data:`CONTRACTS`); a feature must
        say a known ``kind``.  Errors name the plugin and its distribution."""
        plugin, dist = _source
        where = f"{self.kind} {name!r} of plugin {plugin!r} ({dist})"
        if not isinstance(name, str) or not name:
            raise ValueError(f"{self.kind} plugin name must be a non-empty string, got {name!r} "
                             f"(plugin {plugin!r}, {dist})")
        if name in self._entries:
            prev = self._entries[name]
            raise DuplicatePluginError(
                f"{self.kind} {name!r} is already registered by plugin {prev.plugin!r} "
                f"({prev.distribution}); plugin {plugin!r} ({dist}) cannot register it again")
        if params is not None and not dataclasses.is_dataclass(params):
            raise TypeError(f"params of {where} must be a dataclass type, got {params!r}")
        if not callable(obj):
            raise TypeError(f"{where} must be callable, got {type(obj).__name__}")
        _check_contract(self.kind, obj, where)
        if not doc:
            lines = (getattr(obj, "__doc__", None) or "").strip().splitlines()
            doc = lines[0] if lines else ""
        if produces and self.kind != "stage":
            raise ValueError(f"{where}: only a stage produces artifacts (produces={produces!r})")
        self._entries[name] = Entry(self.kind, name, obj, params, plugin, dist, doc, tuple(produces))

    def get(self, name: str) -> Entry:
        try:
            return self._entries[name]
        except KeyError:
            raise UnknownPluginError(self.kind, name, list(self._entries)) from None

    def names(self) -> list[str]:
        return sorted(self._entries)

    def entries(self) -> list[Entry]:
        return [self._entries[n] for n in self.names()]

    def __contains__(self, name: str) -> bool:
        return name in self._entries

    def __len__(self) -> int:
        return len(self._entries)


class ScopedRegistry:
    """What a ``pps_register_*`` hook receives: :meth:`add` of one kind's registry, on behalf of
    one plugin.  ``kind`` and ``names()`` tell what is registered so far."""

    def __init__(self, registry: Registry, plugin: str, distribution: str):
        self._registry, self._source = registry, (plugin, distribution)
        self.kind = registry.kind

    def add(self, name: str, obj: Any, *, params: type | None = None, doc: str = "",
            produces: tuple[str, ...] = ()) -> None:
        """Register ``obj`` under ``name`` (see :meth:`Registry.add`)."""
        self._registry.add(name, obj, params=params, doc=doc, produces=produces, _source=self._source)

    def names(self) -> list[str]:
        return self._registry.names()


def _check_contract(kind: str, obj: Any, where: str) -> None:
    """A factory (or a feature's ``__call__``) accepts the documented positional arguments."""
    args, returns = CONTRACTS[kind]
    if kind == "feature":
        from ppsframework.features import FEATURE_KINDS

        feature_kind = getattr(obj, "kind", None)
        if feature_kind not in FEATURE_KINDS:
            raise ValueError(f"{where}: kind {feature_kind!r} is not a feature kind; allowed: "
                             f"{', '.join(FEATURE_KINDS)} (a feature of no known kind would never be evaluated)")
    if kind == "leaf":
        from py_trees.behaviour import Behaviour

        if not (inspect.isclass(obj) and issubclass(obj, Behaviour) and callable(getattr(obj, "ports_of", None))):
            raise TypeError(f"{where}: a leaf is a class deriving ppsframework.actions.behaviours.Leaf (a py_trees "
                            f"Behaviour that declares its ports, so that tree files can build it), got {obj!r}")
    try:
        signature = inspect.signature(obj)
    except (TypeError, ValueError):  # a builtin without a signature: nothing to check
        return
    try:
        signature.bind(*args)
    except TypeError as exc:
        raise TypeError(f"{where}: a {kind} is called as ({', '.join(args)}) and returns {returns}; "
                        f"its signature {signature} does not accept that ({exc})") from None

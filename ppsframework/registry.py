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
    are wired to (:func:`ppsframework.artifacts.artifact_ref`)."""
    produces_when: dict[str, str] = dataclasses.field(default_factory=dict)
    """(stages) {artifact type: a params field}: a type produced only while that field is true (a
    grasp stage's successes are ``wrist_examples`` with ``share_examples``)."""
    key: str = ""
    """(a stage type that does one thing several ways) The params field that picks the way:
    ``sweep``'s ``choice``, ``babble``'s ``seeding``; "" for a type of one way."""
    variants: dict[str, "Entry"] = dataclasses.field(default_factory=dict)
    """With ``key``: each way (``choice: aperture``, ...) as an entry of its own: its factory,
    params, doc, artifacts and the plugin that registered it."""

    def variant_of(self, params: Any) -> "Entry":
        """The variant whose params ``params`` are (this entry itself for a type of one way)."""
        if not self.key:
            return self
        for v in self.variants.values():
            if type(params) is v.params:
                return v
        raise TypeError(f"{self.kind} {self.name!r}: {type(params).__name__} is the params of none of its "
                        f"variants ({', '.join(self.variants)})")

    def produces_for(self, params: Any) -> tuple[str, ...]:
        """The artifact types a stage of this type with ``params`` produces (its variant's)."""
        way = self.variant_of(params)
        return tuple(a for a in way.produces if a not in way.produces_when
                     or bool(getattr(params, way.produces_when[a])))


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
            produces: tuple[str, ...] = (), produces_when: dict[str, str] | None = None,
            variant: tuple[str, str] | None = None, default: bool = False,
            _source: tuple[str, str] = ("(direct)", "(not installed)")) -> None:
        """Register ``obj`` under ``name``.  ``params``, when given, must be a dataclass type; a
        factory must take the kind's documented arguments (:data:`CONTRACTS`); a feature must
        say a known ``kind``.  Errors name the plugin and its distribution.

        A stage type that does one thing several ways is registered a way at a time, by any
        plugin: ``variant=("choice", "aperture")`` adds the way ``aperture`` to the type ``name``,
        picked in a curriculum by ``params.choice: aperture``; ``default=True`` makes it the way a
        stage that leaves the key out gets.  Each way has its own factory, params and artifacts."""
        plugin, dist = _source
        if variant is not None:
            self._add_variant(name, variant, obj, params=params, doc=doc, produces=produces,
                              produces_when=produces_when, default=default, _source=_source)
            return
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
        when = dict(produces_when or {})
        fields = {f.name for f in dataclasses.fields(params)} if params is not None else set()
        for artifact, flag in when.items():
            if artifact not in produces or flag not in fields:
                raise ValueError(f"{where}: produces_when {artifact!r}: {flag!r} must name an artifact it "
                                 f"produces ({', '.join(produces) or 'none'}) and a field of its params")
        self._entries[name] = Entry(self.kind, name, obj, params, plugin, dist, doc, tuple(produces),
                                    produces_when=when)

    def _add_variant(self, name: str, variant: tuple[str, str], obj: Any, *, params, doc, produces,
                     produces_when, default, _source) -> None:
        from ppsframework.config import Variants

        plugin, dist = _source
        if self.kind != "stage":
            raise ValueError(f"{self.kind} {name!r} of plugin {plugin!r} ({dist}): only a stage type has "
                             f"variants (variant={variant!r})")
        key, value = variant
        if not (isinstance(key, str) and key and isinstance(value, str) and value):
            raise ValueError(f"stage {name!r} of plugin {plugin!r} ({dist}): variant must be (key, value), two "
                             f"non-empty strings, got {variant!r}")
        if params is None:
            raise TypeError(f"stage {name!r} {key} {value!r} of plugin {plugin!r} ({dist}): a variant needs its "
                            "params dataclass (the key picks it)")
        one = Registry(self.kind)
        one.add(f"{name}[{key}={value}]", obj, params=params, doc=doc, produces=produces,
                produces_when=produces_when, _source=_source)
        entry = one.get(f"{name}[{key}={value}]")
        entry = dataclasses.replace(entry, name=value)
        base = self._entries.get(name)
        if base is None:
            base = self._entries[name] = Entry(self.kind, name, None, Variants(key, {}), plugin, dist,
                                               key=key)
            base = self._entries[name] = dataclasses.replace(base, obj=_dispatcher(base))
        elif base.key != key:
            how = f"its variants are picked by {base.key!r}" if base.key else "it is a type of one way"
            raise DuplicatePluginError(f"stage {name!r} is already registered by plugin {base.plugin!r} "
                                       f"({base.distribution}) and {how}; plugin {plugin!r} ({dist}) cannot add "
                                       f"the variant {key} = {value!r}")
        if value in base.variants:
            prev = base.variants[value]
            raise DuplicatePluginError(f"stage {name!r} {key} {value!r} is already registered by plugin "
                                       f"{prev.plugin!r} ({prev.distribution}); plugin {plugin!r} ({dist}) "
                                       "cannot register it again")
        if any(v.params is params for v in base.variants.values()):
            raise ValueError(f"stage {name!r} {key} {value!r} of plugin {plugin!r} ({dist}): its params "
                             f"{params.__name__} are another variant's; each variant needs its own class")
        if default and base.params.default:
            raise DuplicatePluginError(f"stage {name!r}: {base.params.default!r} is already its default "
                                       f"{key}; plugin {plugin!r} ({dist}) cannot make {value!r} the default too")
        base.variants[value] = entry
        base.params.options[value] = params
        if default:
            base.params.default = value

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
            produces: tuple[str, ...] = (), produces_when: dict[str, str] | None = None,
            variant: tuple[str, str] | None = None, default: bool = False) -> None:
        """Register ``obj`` under ``name`` (see :meth:`Registry.add`)."""
        self._registry.add(name, obj, params=params, doc=doc, produces=produces, produces_when=produces_when,
                           variant=variant, default=default, _source=self._source)

    def names(self) -> list[str]:
        return self._registry.names()


def _dispatcher(entry: Entry):
    """A variant type's factory: the factory of the variant its params belong to."""
    def create(params):
        return entry.variant_of(params).obj(params)

    create.__doc__ = f"A {entry.name} stage, made by the factory of the variant its params pick."
    return create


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

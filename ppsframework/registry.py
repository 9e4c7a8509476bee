"""Named plugins of one kind, as the registration hooks fill them (:class:`Registry`), and one
registered plugin (:class:`Entry`).  The hook specifications and the plugin manager both use it."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from ppsframework.errors import DuplicatePluginError, UnknownPluginError

KINDS = ("body", "perception", "feature", "stage")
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


class Registry:
    """Named plugins of one kind.  ``add`` validates; ``get`` names the known ones on a miss."""

    def __init__(self, kind: str):
        if kind not in KINDS:
            raise ValueError(f"unknown plugin kind {kind!r}; allowed: {', '.join(KINDS)}")
        self.kind = kind
        self._entries: dict[str, Entry] = {}
        self._source = ("?", "?")

    def add(self, name: str, obj: Any, *, params: type | None = None, doc: str = "") -> None:
        """Register ``obj`` under ``name``.  ``params``, when given, must be a dataclass type."""
        if not isinstance(name, str) or not name:
            raise ValueError(f"{self.kind} plugin name must be a non-empty string, got {name!r}")
        if name in self._entries:
            prev = self._entries[name]
            raise DuplicatePluginError(
                f"{self.kind} {name!r} is already registered by plugin {prev.plugin!r} "
                f"({prev.distribution}); plugin {self._source[0]!r} ({self._source[1]}) "
                "cannot register it again")
        if params is not None and not dataclasses.is_dataclass(params):
            raise TypeError(f"params of {self.kind} {name!r} must be a dataclass type, got {params!r}")
        if not callable(obj):
            raise TypeError(f"{self.kind} {name!r} must be callable, got {type(obj).__name__}")
        if not doc:
            lines = (getattr(obj, "__doc__", None) or "").strip().splitlines()
            doc = lines[0] if lines else ""
        self._entries[name] = Entry(self.kind, name, obj, params, *self._source, doc)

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

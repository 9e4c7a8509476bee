"""Errors raised by the core, each naming the offending value and what is allowed."""
from __future__ import annotations


class PluginError(Exception):
    """Base class of plugin-registry errors."""


class DuplicatePluginError(PluginError, ValueError):
    """A plugin of a kind was registered under a name that is already taken."""


class UnknownPluginError(PluginError, LookupError):
    """A plugin was asked for by a name that is not registered; the message lists the names."""

    def __init__(self, kind: str, name: str, known: list[str]):
        self.kind, self.name, self.known = kind, name, known
        listed = ", ".join(sorted(known)) or "(none)"
        super().__init__(f"unknown {kind} {name!r}; registered {kind} names: {listed}")

    def __str__(self) -> str:  # LookupError would quote the message
        return self.args[0]


class RenderingUnavailableError(RuntimeError):
    """No usable Vulkan device: says what to install."""

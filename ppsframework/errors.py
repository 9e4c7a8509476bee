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


class WorkerLost(RuntimeError):
    """A worker process running a stage's trials died (killed, out of memory, its node gone).
    Every trial that had finished is recorded; running the same command again resumes."""


#: The exceptions by which joblib's backends say that a worker died rather than that a trial
#: failed: loky's (``processes``), Ray's and Dask's, matched by name so that the core imports none.
WORKER_LOST_ERRORS = ("TerminatedWorkerError", "BrokenProcessPool", "RayActorError", "WorkerCrashedError",
                      "NodeDiedError", "ActorUnavailableError", "KilledWorker")


def is_worker_lost(exc: BaseException) -> bool:
    """Does ``exc`` say that a worker process died (:data:`WORKER_LOST_ERRORS`)?"""
    return any(cls.__name__ in WORKER_LOST_ERRORS for cls in type(exc).__mro__)

"""The built-in leaves (``ppsframework.actions.behaviours``), registered under their class names for XML trees."""
from __future__ import annotations

from ppsframework.actions import behaviours
from ppsframework.hookspecs import hookimpl


def builtin_leaves() -> dict[str, type]:
    """Every concrete leaf class of ``ppsframework.actions.behaviours`` by class name."""
    return behaviours.leaf_classes()


@hookimpl
def pps_register_leaves(registry) -> None:
    for tag, cls in builtin_leaves().items():
        registry.add(tag, cls)

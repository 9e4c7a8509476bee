"""The built-in leaves (``actions.behaviours``), registered under their class names for XML trees."""
from __future__ import annotations

import inspect

from actions import behaviours
from ppsframework.hookspecs import hookimpl

#: Bases that are not leaves of their own.
_ABSTRACT = (behaviours.Leaf, behaviours.MotionLeaf)


def builtin_leaves() -> dict[str, type]:
    """Every concrete leaf class of ``actions.behaviours`` by class name."""
    return {name: cls for name, cls in inspect.getmembers(behaviours, inspect.isclass)
            if issubclass(cls, behaviours.Leaf) and cls not in _ABSTRACT and cls.__module__ == behaviours.__name__}


@hookimpl
def pps_register_leaves(registry) -> None:
    for tag, cls in builtin_leaves().items():
        registry.add(tag, cls)

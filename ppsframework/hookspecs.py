"""Hook specifications of ppsframework (pluggy project name ``ppsframework``).

A plugin is a module or object with functions marked by :data:`hookimpl`.  Installed packages
declare their plugin modules under the entry-point group ``ppsframework``::

    [project.entry-points.ppsframework]
    my_body = "my_package.my_body_plugin"

Each ``pps_register_*`` hook is called once, when the plugin manager is built, with a
:class:`~ppsframework.registry.Registry` for one kind of plugin.  The implementation calls
``registry.add(name, factory, params=...)`` for each thing it offers; a name already taken in that
kind is an error.  The hooks return nothing.
"""
from __future__ import annotations

import pluggy

PROJECT = "ppsframework"
ENTRY_POINT_GROUP = "ppsframework"

hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)

from ppsframework.registry import Registry


@hookspec
def pps_register_bodies(registry: Registry) -> None:
    """Register bodies: simulated (or real) worlds with a robot, its senses and its ground truth.

    ``registry.add(name, factory, params=ParamsDataclass)``; ``factory(params, seed)`` returns an
    object implementing :class:`ppsframework.body.Body`.  ``params`` is an instance of the
    dataclass, validated from the Hydra config group ``body/``.
    """


@hookspec
def pps_register_perception(registry: Registry) -> None:
    """Register perception backends: percept -> hand and object representations.

    ``registry.add(name, factory, params=ParamsDataclass)``; ``factory(params, body_info)``
    returns an object implementing :class:`ppsframework.perception.Perception`.
    """


@hookspec
def pps_register_features(registry: Registry) -> None:
    """Register feature functions that score every PPS-graph node against a situation.

    ``registry.add(name, feature)``; ``feature`` implements
    :class:`ppsframework.features.FeatureFunction` (a ``kind`` attribute says which learning
    stage evaluates it, and ``__call__(graph, situation, k)`` returns one value per node).
    """


@hookspec
def pps_register_stages(registry: Registry) -> None:
    """Register curriculum stages by type name.

    ``registry.add(name, factory, params=ParamsDataclass)``; ``factory(params)`` returns an object
    implementing :class:`ppsframework.curriculum.Stage`.
    """

"""Hook specifications of ppsframework (pluggy project name ``ppsframework``).

A plugin is a module or object with functions marked by :data:`hookimpl`.  Installed packages
declare their plugin modules under the entry-point group ``ppsframework``::

    [project.entry-points.ppsframework]
    my_body = "my_package.my_body_plugin"

Each ``pps_register_*`` hook is called once per plugin, when the plugin manager is built, with
that plugin's view of the :class:`~ppsframework.registry.Registry` of one kind.  The
implementation calls ``registry.add(name, factory, params=...)`` for each thing it offers.  A name
already taken in that kind, a factory that does not take the documented arguments, or a feature
of no known kind is an error naming the plugin and its distribution.  The hooks return nothing.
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

    ``registry.add(name, factory, params=ParamsDataclass)``; ``factory(params, scene)`` returns an
    object implementing :class:`ppsframework.body.Body`.  ``params`` is an instance of the
    dataclass, validated from the Hydra config group ``body/``; ``scene`` is the
    :class:`ppsframework.config.SceneConfig` of the objects the body places on its table.
    """


@hookspec
def pps_register_perception(registry: Registry) -> None:
    """Register perception backends: percept -> hand and object representations.

    ``registry.add(name, factory, params=ParamsDataclass)``; ``factory(params, body_info)``
    returns an object implementing :class:`ppsframework.representation.Perception`.
    ``body_info`` is the body's :class:`ppsframework.body.BodyInfo`.
    """


@hookspec
def pps_register_features(registry: Registry) -> None:
    """Register feature functions that score every PPS-graph node against a situation.

    ``registry.add(name, feature)``; ``feature`` implements
    :class:`ppsframework.features.FeatureFunction`: its ``kind`` (one of
    ``ppsframework.features.FEATURE_KINDS``; another is an error at registration) says which
    learning stage evaluates it, and ``__call__(graph, situation)`` returns a :class:`numpy.ndarray`,
    one value per node of the graph.
    """


@hookspec
def pps_register_stages(registry: Registry) -> None:
    """Register curriculum stages by type name.

    ``registry.add(name, factory, params=ParamsDataclass)``; ``factory(params)`` returns an object
    implementing :class:`ppsframework.curriculum.Stage`.
    """


@hookspec
def pps_register_leaves(registry: Registry) -> None:
    """Register behaviour-tree leaves by the tag XML trees use for them.

    ``registry.add(tag, leaf_class)``; ``factory(name)``, with an XML element's other attributes
    as keyword arguments, returns a :class:`py_trees.behaviour.Behaviour`.  The class derives
    :class:`ppsframework.actions.behaviours.Leaf` (a py_trees ``Behaviour`` that declares its ports, as tree
    files need); another is an error at registration.
    """

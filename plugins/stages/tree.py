"""``trials`` with ``skill: tree``: a skill composed as an XML file (BehaviorTree.CPP format,
from the registered leaves), run on a placement set with no Python: ``{type: trials, params:
{skill: tree, tree: skills/my.xml, arguments: {...}}}``.

Its trials run through :func:`ppsframework.plugins.stages.trials.run_trials` like the built-in reach and
grasp stages' (records, resume, workers, ground truth for evaluation only); the learned choices
its leaves need come from ``learned_from`` (left out: everything learned before the stage).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from ppsframework.actions.services import WatchParams
from ppsframework.actions.tree_xml import load_tree
from ppsframework.actions.trees import write_tree
from ppsframework.artifacts import learned_choices, learned_ref
from ppsframework.config import bounded, placement_stream
from ppsframework.curriculum import Stage, StageContext
from ppsframework.hookspecs import hookimpl
from ppsframework.plugins.stages.trials import placements, run_trials, summarise_trials


@dataclass
class TreeParams:
    tree: str = ""
    """The XML file (absolute, or relative to the directory pps-run starts in)."""
    tree_id: str = ""
    """The BehaviorTree to run (default: the file's main_tree_to_execute)."""
    arguments: dict = field(default_factory=dict)
    """The tree's arguments ({name: value}; its <TreeNodesModel> SubTree entry declares them,
    with their types and defaults)."""
    placements: str = placement_stream("train")
    """train | test | eval"""
    trials: int = bounded(40, ge=1)
    n_blocks: int = bounded(1, ge=1)
    aperture: float = bounded(1.0, ge=0.0, le=1.0)
    retries: int = bounded(12, ge=0)
    """What a RetryIfOccluded-style Repeat may read as ``Services.max_retries``."""
    stop_on_reflex: Optional[bool] = None
    """Whether StopArmOnReflex(policy=learned) stops the arm (None: not learned, it carries on)."""
    learned_from: Optional[dict] = learned_ref()
    """The learned choices the leaves may use, {artifact type: the finished stage that learned it}
    (a list of stages for ``wrist_examples``).  Left out: everything learned before this stage,
    each type from its latest producer (pps-run --validate prints it)."""
    watch: WatchParams = field(default_factory=WatchParams)

    def __post_init__(self):
        if not self.tree:
            raise ValueError("tree stage: params.tree is required (the path of a BehaviorTree.CPP XML file)")


def registered_leaves(plugins) -> dict[str, type]:
    return {e.name: e.obj for e in plugins.registry("leaf").entries()}


class TreeStage(Stage):
    """Run the XML tree's skill once per placement; its summary is the trials' verdicts beside
    ground truth."""

    def __init__(self, params: TreeParams):
        super().__init__(params)
        from ppsframework.plugin_manager import build_plugin_manager

        self.path = Path(params.tree).expanduser().resolve()
        # the file is checked (and built once) now, before the run does any work
        load_tree(self.path, registered_leaves(build_plugin_manager()), params.tree_id or None,
                  dict(params.arguments))

    def run(self, ctx: StageContext) -> dict:
        p = self.params
        leaves = registered_leaves(ctx.plugins)
        make = functools.partial(load_tree, str(self.path), leaves, p.tree_id or None, dict(p.arguments))
        saved = ctx.run_dir / "trees" / f"{ctx.name}.source.xml"
        text = self.path.read_text()
        if len(ctx.records) and saved.exists() and saved.read_text() != text:
            raise RuntimeError(f"{ctx.name}: {self.path} changed since this stage's first "
                               f"{len(ctx.records)} trials ran ({saved} holds what they ran); restore it "
                               "or start a new run directory")
        saved.parent.mkdir(parents=True, exist_ok=True)
        saved.write_text(text)
        root = make()
        write_tree(root, ctx.run_dir / "trees", ctx.name)
        learned = learned_choices(ctx, dict(p.learned_from or {}))
        run_trials(ctx, placements(ctx, p.placements, p.trials, p.n_blocks), make, learned, p)
        return {**summarise_trials(ctx.records.records), "tree": str(self.path), "method": root.name,
                "placements": p.placements}

    def report(self, run_dir, name, summary, records) -> list[str]:
        return [f"## {name}: the tree of {summary['tree']}", "",
                f"{summary['method']} on {summary['trials']} {summary['placements']} placements: the agent saw "
                f"a bump at the final node {summary['observed_bump_final']} times, ground truth "
                f"{summary['true_bump']}; grasps {summary['grasp']} (ground truth {summary['true_grasp']}).", ""]


def make_tree_stage(params: TreeParams) -> TreeStage:
    """A skill from an XML behaviour tree, run on a placement set."""
    return TreeStage(params)


@hookimpl
def pps_register_stages(registry) -> None:
    registry.add("trials", make_tree_stage, params=TreeParams, variant=("skill", "tree"))

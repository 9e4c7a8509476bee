"""Trials in joblib worker processes: each worker builds the run's world once and keeps it."""
from __future__ import annotations

import json
from pathlib import Path

from joblib import Parallel, delayed

_WORKER: dict = {}


def _context(run_dir: str, name: str, index: int, seed: int):
    """This process's world and stage context for ``run_dir`` (built on first use)."""
    from omegaconf import OmegaConf

    from ppsframework.body import AgentView
    from ppsframework.curriculum import Artifacts, Experimenter, StageContext
    from ppsframework.world import build_world

    if _WORKER.get("run_dir") != run_dir:
        if "world" in _WORKER:
            _WORKER["world"].body.close()
        cfg = OmegaConf.create(json.loads((Path(run_dir) / "run.json").read_text())["config"])
        world = build_world(cfg)
        _WORKER.clear()
        _WORKER.update(run_dir=run_dir, world=world, artifacts=Artifacts(Path(run_dir)))
    # a stage may have grown the graph since this process last read it (approach_babble)
    stamp = _graph_stamp(Path(run_dir))
    if _WORKER.get("graph_stamp") != stamp:
        _WORKER.update(artifacts=Artifacts(Path(run_dir)), graph_stamp=stamp)
    world = _WORKER["world"]
    body = world.body
    return StageContext(name, index, seed, Path(run_dir), AgentView(body), body.is_safe,
                        world.perception, world.plugins, Experimenter(body), None,
                        _WORKER["artifacts"])


def _graph_stamp(run_dir: Path):
    path = run_dir / "graph.npz"
    return path.stat().st_mtime_ns if path.exists() else None


def _run(run_dir, name, index, seed, i, place, make_tree, learned, p, aperture):
    from plugins.stages.reach import one_trial

    return one_trial(_context(run_dir, name, index, seed), i, place, make_tree, learned, p, aperture)


def parallel_trials(ctx, jobs, make_tree, p, aperture):
    """Results of ``one_trial`` for each (index, placement, learned choices), in order, as
    they finish."""
    args = (str(ctx.run_dir), ctx.name, ctx.index, ctx.seed)
    return Parallel(n_jobs=ctx.workers, return_as="generator")(
        delayed(_run)(*args, i, place, make_tree, learned, p, aperture) for i, place, learned in jobs)

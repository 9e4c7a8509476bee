"""Running trials: one trial per placement, each from a reset world with a fresh tree, recorded
in order and resumable from where the records end; in joblib worker processes when the run has
more than one (each worker builds the run's world once and keeps it).  The reach and grasp
stages all run their trials through :func:`run_trials`, and so may a third party's stage:

    learned = learned_artifacts(ctx, params)   # what the params' *_from fields are wired to
    run_trials(ctx, placements(ctx, "train", 40, 1), make_tree, learned, params)

``params`` gives ``aperture``, ``retries`` and ``watch`` (``ReachParams`` has them);
``make_tree()`` builds a fresh tree for each trial (a module-level function, so that worker
processes can be handed it).  Each record holds the plan, what the agent observed and, apart,
ground truth (``truth``), for evaluation only.
"""
from __future__ import annotations

import collections
import json
import os
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed, parallel_config

from ppsframework.actions.trees import run_tree
from ppsframework.curriculum import StageContext
from ppsframework.errors import WorkerLost, is_worker_lost
from ppsframework.records import Observed, TrialRecord, Truth, encode_rep, jsonable, trial_records
from ppsframework.plugins.stages import common
from ppsframework.artifacts import learned_artifacts, learned_choices  # noqa: F401  (the public API, with run_trials)
from ppsframework.plugins.stages.common import placements  # noqa: F401  (the public API, with run_trials)


def run_trials(ctx: StageContext, places, make_tree, learned, p, *, aperture: float | None = None,
               first: int = 0, extra=None, new_examples=None, scene=None) -> list[dict]:
    """Run (and record, in order) one trial per placement with a fresh tree each, from where the
    records end.  ``learned`` is the learned choices, or a function of the trial index giving
    them (a sweep that varies one choice).  ``extra(i)`` adds fields to a record.
    ``new_examples(record)`` (a :class:`TrialRecord`) gives the wrist examples a finished trial
    teaches (``artifacts.new_example``): they join ``wrist_examples`` for every trial after it,
    those of the trials recorded before a resume included, and are returned.
    With ``ctx.workers`` > 1 the trials run in that many joblib worker processes, each with its
    own world; a trial depends only on its index, placement and the learned choices, so the
    records are the same as a sequential run's.  With ``new_examples`` they run side by side
    too: each with the examples known when it began, and its record is taken only when the
    examples learned meanwhile would have answered every query its tree made of them in the
    same way (``ExampleSet.agrees``); otherwise it runs again, with them."""
    aperture = p.aperture if aperture is None else aperture
    base = learned if callable(learned) else (lambda _i: learned)
    grown: list[dict] = []
    if new_examples is not None:
        for r in ctx.records.records[first:first + len(places)]:
            grown += new_examples(TrialRecord.from_json(r))

        def choices(i: int) -> dict:
            mine = base(i)
            return {**mine, "wrist_examples": list(mine.get("wrist_examples", [])) + grown}
    else:
        choices = base
    n = first + len(places)
    todo = list(range(len(ctx.records), n))
    if ctx.workers > 1 and len(todo) > 1:
        if new_examples is None:
            results = parallel_trials(ctx, [(i, places[i - first], choices(i)) for i in todo], make_tree, p,
                                      aperture, scene)
        else:
            results = _side_by_side(ctx, todo, first, places, make_tree, choices, p, aperture, scene)
    else:
        results = (one_trial(ctx, i, places[i - first], make_tree, choices(i), p, aperture, scene)
                   for i in todo)
    with ctx.progress(n, initial=len(ctx.records)) as bar:
        for i, (rec, frames) in zip(todo, results):
            if extra is not None:
                rec.update(extra(i))
            if frames is not None:
                _keep_frames(ctx, i, frames)
            ctx.records.append(rec)
            if new_examples is not None:
                grown.extend(new_examples(TrialRecord.from_json(rec)))
            bar.update(1)
    return grown


def _side_by_side(ctx: StageContext, todo: list[int], first: int, places, make_tree, choices, p, aperture, scene):
    """The results of the trials ``todo`` in order, for a stage whose trials learn from each
    other (``run_trials``'s ``new_examples``): ``ctx.workers`` trials at a time, each with the
    choices known when it began (``choices(i)``, which grows as the caller takes results).  A
    result is given only when the examples it did not know would have given every query in its
    log the same answer; else the trial runs again, first of the next set, when all before it
    are known (so it always agrees then).  Counts the trials run again in the stage's cost."""
    from ppsframework.choices import ExampleSet

    done: dict[int, tuple] = {}
    cost = ctx.extra.setdefault("worker_cost", collections.Counter())
    pos = 0
    while pos < len(todo):
        batch = [i for i in todo[pos:] if i not in done][:ctx.workers]
        known = {i: choices(i) for i in batch}
        for i, (rec, frames, log) in zip(batch, parallel_calls(
                ctx, _consulting_trial, [(i, places[i - first], make_tree, known[i], p, aperture, scene)
                                         for i in batch])):
            done[i] = (rec, frames, log, len(known[i]["wrist_examples"]))
        while pos < len(todo) and todo[pos] in done:
            i = todo[pos]
            rec, frames, log, n_known = done.pop(i)
            now = choices(i)["wrist_examples"]
            if len(now) != n_known and (log is None or not ExampleSet.from_dicts(now).agrees(log)):
                cost["trials_run_again"] += 1
                break  # run again, first of the next set, with every example before it
            pos += 1
            yield rec, frames


def _consulting_trial(ctx: StageContext, i: int, place, make_tree, learned: dict, p, aperture: float, scene=None):
    """``one_trial``'s record and frames, and the log of the queries its tree made of the wrist
    examples (None when it read them otherwise)."""
    consulted: list = []
    rec, frames = one_trial(ctx, i, place, make_tree, learned, p, aperture, scene, consulted=consulted)
    return rec, frames, consulted[0]


def outcome_counts(records: list[TrialRecord]) -> dict:
    """miss, bump, palmar_bump, grasp (the agent's classification) and true_grasp."""
    out = {k: 0 for k in OUTCOMES}
    for r in records:
        out[r.observed.outcome] += 1
    out["true_grasp"] = int(sum(r.truth.grasp for r in records))
    return out


OUTCOMES = ("miss", "bump", "palmar_bump", "grasp")


def summarise_trials(records: list[dict]) -> dict:
    """The figures every trial stage can give: trials, the agent's verdicts (a bump at the final
    node, anywhere; miss / bump / palmar_bump / grasp) beside ground truth (bump, grasp), and
    trees that failed before acting."""
    typed = trial_records(records)
    n = len(typed)
    out = {"trials": n,
           "observed_bump_final": int(sum(r.observed.bump_final for r in typed)),
           "observed_bump_any": int(sum(r.observed.bump_any for r in typed)),
           "true_bump": int(sum(r.truth.bump for r in typed)),
           **outcome_counts(typed),
           "failed_trees": int(sum(r.status != "SUCCESS" for r in typed))}
    for key, count in (("reliability_final", out["observed_bump_final"]), ("reliability_true", out["true_bump"]),
                       ("grasp_rate", out["grasp"]), ("true_grasp_rate", out["true_grasp"])):
        out[key] = round(count / n, 3) if n else 0.0
    return out


def set_up_trial(ctx: StageContext, place, aperture: float, scene=None) -> None:
    """The world as a trial starts in (experimenter's side): the scene's objects (``scene``, a
    ``SceneConfig``; None, the run's own), the arm at rest at the graph's home node with the
    gripper at ``aperture``, the blocks at ``place``."""
    ctx.world.use_scene(scene)
    graph = ctx.artifacts.graph
    ctx.world.reset_arm(graph.q[graph.home], aperture)
    ctx.world.place_blocks(place)


def one_trial(ctx: StageContext, i: int, place, make_tree, learned: dict, p, aperture: float,
              scene=None, consulted: list | None = None):
    """One trial from a reset world: the record, and the frames when it was a grasp.  ``scene``
    (a ``SceneConfig``) puts other objects on the table for it; None, the run's own.  Given a
    list, ``consulted`` gets the log of the queries the tree made of the wrist examples (None
    when it read them otherwise: ``ExampleSet``)."""
    set_up_trial(ctx, place, aperture, scene)
    services = common.services(ctx, i, learned, p.watch, aperture, p.retries, getattr(p, "stop_on_reflex", None))
    out = run_tree(make_tree(), services)
    if consulted is not None:
        examples = services.learned.wrist_examples
        consulted.append(None if examples.read_raw else list(examples.consulted))
    blocks = common.truth_of_blocks(ctx.world.ground_truth())
    target = out.get("target")
    result = dict(out.get("result") or {})
    name = _block_name(ctx, target, blocks)
    block = blocks.get(name) if name is not None else next(iter(blocks.values()), None)
    plan = out.get("plan", {})
    observed = Observed(**{k: result.pop(k) for k in ("bump_any", "bump_final", "iou", "palmar_bump", "grasp",
                                                      "outcome") if k in result},
                        ious=(out.get("outcome") or {}).get("ious", {}), other=result)
    truth = Truth(bool(block["displaced"]) if block else False, bool(block["held"]) if block else False, blocks,
                  _approach_truth(ctx, plan, name))
    # among several objects, the others as the agent saw them at home: what learn_obstacles
    # learns from (a one-object trial's record has no such field)
    others = [encode_rep(o) for label, o in (out.get("objects") or {}).items()
              if target is not None and label != target.label] if len(place.xy) > 1 else []
    rec = TrialRecord(i, place.xy, aperture, out["status"], out["failed_at"], plan, out.get("candidate_group"),
                      encode_rep(target), dict(out.get("forward") or {}), out.get("grasp_check"), observed, truth,
                      {**({"obstacles": others} if others else {}), "trace": out["trace"]})
    frames = None
    if observed.outcome == "grasp":
        frames = {"forward": np.array(out.get("forward_frames") or []),
                  "back": np.array([s.rgb for s in (out.get("returned") or {}).get("senses", [])])}
    return jsonable(rec.to_json()), frames


def _block_name(ctx: StageContext, target, blocks: dict) -> str | None:
    """The placed block the agent's target is (experimenter's side): the block of the target's
    label, for a perception that names objects as the scene does (``labels_are_names``, e.g.
    by colour); for one that does not (``pointcloud``: by position), the trial's only block."""
    if target is None:
        return None
    if getattr(ctx.perception, "labels_are_names", True) or len(blocks) != 1:
        return target.label
    return next(iter(blocks))


def _approach_truth(ctx: StageContext, plan: dict, block: str | None) -> dict | None:
    """Ground truth of the pose the trial aimed for (q*_f as pushed, the chosen wrist roll)
    against the target block as placed; None without a corrected final pose."""
    q = plan.get("q_pushed", plan.get("q_corrected"))
    if q is None or block is None:
        return None
    q = np.array(q, dtype=float)
    if plan.get("wrist") is not None:
        q[ctx.agent.info.wrist_joint] = plan["wrist"]
    return ctx.world.approach_truth(q, block)


def _keep_frames(ctx: StageContext, i: int, frames: dict) -> None:
    """The RGB percepts of the stage's first successful grasp, forward and return (for the
    report's strip of frames)."""
    d = ctx.run_dir / "frames"
    if d.exists() and any(d.glob(f"{ctx.name}_*.npz")):
        return
    d.mkdir(exist_ok=True)
    np.savez_compressed(d / f"{ctx.name}_{i}.npz", **frames)


# ---------------------------------------------------------------------------- worker processes
_WORKER: dict = {}


def _context(run_dir: str, name: str, index: int, seed: int):
    """This process's world and stage context for ``run_dir`` (built on first use)."""
    from omegaconf import OmegaConf

    from ppsframework.body import AgentView
    from ppsframework.artifacts import Artifacts
    from ppsframework.curriculum import Experimenter, StageContext
    from ppsframework.world import build_world

    if _WORKER.get("run_dir") != run_dir:
        if "world" in _WORKER:
            _WORKER["world"].body.close()
        cfg = OmegaConf.create(json.loads((Path(run_dir) / "run.json").read_text())["config"])
        world = build_world(cfg)
        _WORKER.clear()
        _WORKER.update(run_dir=run_dir, world=world, artifacts=Artifacts(Path(run_dir)),
                       streams=dict(cfg.get("placements") or {}))
    # a stage may have grown the graph since this process last read it (approach_babble)
    stamp = _graph_stamp(Path(run_dir))
    if _WORKER.get("graph_stamp") != stamp:
        _WORKER.update(artifacts=Artifacts(Path(run_dir)), graph_stamp=stamp)
    world = _WORKER["world"]
    body = world.body
    return StageContext(name, index, seed, Path(run_dir), AgentView(body), body.is_safe,
                        world.perception, world.plugins, Experimenter(body, world.scene), None,
                        _WORKER["artifacts"], streams=_WORKER["streams"])


def _graph_stamp(run_dir: Path):
    path = run_dir / "graph.npz"
    return path.stat().st_mtime_ns if path.exists() else None


def _call(run_dir, name, index, seed, fn, args):
    """``fn``'s result in this worker, with the worker's process id and what its body's work has
    cost in it so far (``cost``), which :func:`parallel_calls` takes off again."""
    result = fn(_context(run_dir, name, index, seed), *args)
    return result, os.getpid(), dict(getattr(_WORKER["world"].body, "cost", {}))


#: The cost each worker process had reported when last heard from (a worker lives on across
#: stages): what a stage's workers did is the difference.
_WORKER_COST: dict[int, dict] = {}


def _taking_off_cost(results, ctx: StageContext):
    """The results of :func:`_call`, each without its cost, which is added to the stage's
    ``ctx.extra["worker_cost"]`` (the work of its worker processes)."""
    total = ctx.extra.setdefault("worker_cost", collections.Counter())
    for result, pid, cost in results:
        before = _WORKER_COST.get(pid, {})
        total.update({k: v - before.get(k, 0) for k, v in cost.items()})
        _WORKER_COST[pid] = cost
        yield result


def parallel_calls(ctx: StageContext, fn, arg_lists):
    """``fn(worker_ctx, *args)`` for each of ``arg_lists``, in order, in the run's worker
    processes (each with its own world and this stage's context), on the run's
    ``parallel.backend``.  ``fn`` must be a module-level function whose result depends only on
    its arguments (a trial's index, ...), as ``one_trial``'s does."""
    args = (str(ctx.run_dir), ctx.name, ctx.index, ctx.seed)
    par = ctx.parallel or {}
    backend, address = par.get("backend", "processes"), par.get("address", "")
    calls = [delayed(_call)(*args, fn, tuple(a)) for a in arg_lists]
    with parallel_config(backend=cluster_backend(backend, address, ctx.workers)):
        if backend != "ray":
            return _taking_off_cost(_naming_lost_workers(
                Parallel(n_jobs=ctx.workers, return_as="generator")(calls), ctx, backend), ctx)
    return _taking_off_cost(_naming_lost_workers(_in_batches(calls, ctx.workers, backend), ctx, backend), ctx)


def _naming_lost_workers(results, ctx: StageContext, backend: str):
    """``results`` as they come; a worker's death (``ppsframework.errors.is_worker_lost``) becomes
    a :class:`~ppsframework.errors.WorkerLost` that names the stage and how far its records go."""
    try:
        yield from results
    except Exception as exc:
        if not is_worker_lost(exc):
            raise
        _CLUSTERS.pop(("pool", backend, ctx.workers), None)  # a broken pool is not used again
        raise WorkerLost(f"a worker died during {ctx.name} ({backend} backend: {type(exc).__name__}; "
                         f"{len(ctx.records)} of its trials are recorded)") from exc


def parallel_trials(ctx, jobs, make_tree, p, aperture, scene=None):
    """Results of ``one_trial`` for each (index, placement, learned choices), in order, as
    they finish, on the run's ``parallel.backend``."""
    return parallel_calls(ctx, one_trial, [(i, place, make_tree, learned, p, aperture, scene)
                                           for i, place, learned in jobs])


def _in_batches(calls, workers: int, backend: str):
    """The results of ``calls`` in order, a batch of two per worker at a time (for a joblib
    backend that cannot hand results back as they finish: ray's), so that an interruption
    loses at most the batch in flight.  The pool of workers (and the world each has built) is
    kept for the whole run."""
    import atexit

    key = ("pool", backend, workers)
    if key not in _CLUSTERS:
        with parallel_config(backend=backend):
            pool = Parallel(n_jobs=workers)
        pool.__enter__()
        atexit.register(pool.__exit__, None, None, None)
        _CLUSTERS[key] = pool
    parallel = _CLUSTERS[key]
    size = 2 * workers
    for start in range(0, len(calls), size):
        yield from parallel(calls[start:start + size])


_CLUSTERS: dict = {}


def cluster_backend(backend: str, address: str, workers: int) -> str:
    """The joblib backend name for ``parallel.backend``, its cluster connected (or, with no
    address, started on this machine with ``workers`` single-threaded worker processes) on first
    use and kept for the rest of the run."""
    if backend == "processes":
        return "loky"
    key = (backend, address, workers)
    if key not in _CLUSTERS:
        _CLUSTERS[key] = _connect(backend, address, workers)
    return backend


def _connect(backend: str, address: str, workers: int):
    import atexit

    try:
        if backend == "ray":
            import ray
            from ray.util.joblib import register_ray
        elif backend == "dask":
            from dask.distributed import Client, LocalCluster
        else:
            raise ValueError(f"parallel.backend = {backend!r}; allowed: processes, ray, dask")
    except ImportError as exc:
        raise ImportError(f"parallel.backend = {backend} needs the cluster extra: pip install -e .[cluster] "
                          f"({exc})") from None
    if backend == "ray":
        if not ray.is_initialized():
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
            atexit.register(ray.shutdown)
        register_ray()
        return ray
    import logging

    logging.getLogger("distributed").setLevel(logging.WARNING)  # its INFO lines would fill the run's log
    if address:
        client = Client(address)
    else:  # processes, one thread each: a worker process holds one simulated world
        client = Client(LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                     dashboard_address=None))
    atexit.register(client.close)
    return client

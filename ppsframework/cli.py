"""Console scripts.  Each Hydra main is a few lines that hand the composed config to a plain,
testable function; they write into Hydra's run directory (``hydra.run.dir=...``)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf, open_dict

from ppsframework.report import headline, report_damages, write_report  # noqa: F401  (public here too)


def _run_dir() -> Path:
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)


def _hydra(task):
    import hydra

    from ppsframework.config import conf_dir, register_configs

    register_configs()

    @hydra.main(version_base="1.3", config_path=str(conf_dir()), config_name="config")
    def main(cfg: DictConfig):
        return task(cfg, _run_dir())

    return main()


#: What stops a run with a message and no traceback: bad input, a run directory that cannot be
#: resumed, a file that could not be written (a full disk, a read-only directory).
def _user_errors() -> tuple[type, ...]:
    from ppsframework.config import ConfigError
    from ppsframework.errors import PluginError
    from ppsframework.rundir import ResumeMismatchError, RunDirectoryError

    return ConfigError, PluginError, ResumeMismatchError, RunDirectoryError


#: The run directories of this process's multirun jobs that another process was writing (each
#: refused with a line; the sweep goes on with its other jobs and then exits 2).
_REFUSED: list[Path] = []


def _multirun() -> bool:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    return HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN


def run(cfg: DictConfig, run_dir: Path) -> dict:
    """``pps-run``: the configured curriculum into ``run_dir`` (resuming what is there)."""
    from hydra.core.hydra_config import HydraConfig

    from ppsframework.curriculum import run_curriculum
    from ppsframework.errors import WorkerLost
    from ppsframework.plugin_manager import build_plugin_manager
    from ppsframework.rundir import RunDirectoryInUse, writing
    from ppsframework.world import build_world

    plugins = build_plugin_manager()
    holder = {}

    def make_world():
        holder["world"] = build_world(cfg, plugins)
        return holder["world"]

    overrides = list(HydraConfig.get().overrides.task) if HydraConfig.initialized() else []
    try:
        with writing(run_dir, allow_unlocked=bool(cfg.resume.allow_unlocked)):  # the report too
            summary = run_curriculum(cfg, run_dir, plugins, make_world, overrides=overrides)
            if "world" in holder:
                holder.pop("world").body.close()
            report = write_report(run_dir, plugins)
    except KeyboardInterrupt:
        print(f"\ninterrupted: every finished trial is saved in {run_dir}/records.\n"
              f"resume with: pps-run hydra.run.dir={run_dir} (and the same overrides)",
              file=sys.stderr)
        raise SystemExit(130)
    except RunDirectoryInUse as exc:
        print(f"pps-run: {exc}", file=sys.stderr)
        if _multirun():  # this job is refused; the sweep's other jobs go on
            _REFUSED.append(run_dir)
            return {}
        raise SystemExit(2)
    except WorkerLost as exc:
        print(f"pps-run: {exc}; every finished trial is saved: run the same command again to resume",
              file=sys.stderr)
        raise SystemExit(1)
    except _user_errors() as exc:
        print(f"pps-run: {exc}", file=sys.stderr)
        raise SystemExit(2)
    except OSError as exc:
        print(f"pps-run: {exc.strerror or exc}: {exc.filename or run_dir}. Every "
              f"finished trial is saved; once that is mended, resume with: pps-run "
              f"hydra.run.dir={run_dir} (and the same overrides)", file=sys.stderr)
        raise SystemExit(1)
    finally:
        if "world" in holder:
            holder["world"].body.close()
    print(f"report: {report}")
    return summary


def look(cfg: DictConfig, run_dir: Path) -> dict:
    """``pps-look``: what the agent sees for the current config, as PNGs and numbers."""
    from ppsframework.look import write_look
    from ppsframework.rundir import lock_run_dir
    from ppsframework.world import build_world

    try:
        lock_run_dir(run_dir, allow_unlocked=bool(cfg.resume.allow_unlocked))
        world = build_world(cfg)
    except _user_errors() as exc:
        print(f"pps-look: {exc}", file=sys.stderr)
        raise SystemExit(2)
    body = world.body
    body.hold_marker(bool(cfg.look.marker))
    pose = cfg.look.pose
    q = body.info.rest_q if pose == "rest" else np.asarray(OmegaConf.to_object(pose), dtype=float)
    body.reset_arm(q, aperture=float(cfg.look.aperture))
    if cfg.look.blocks and world.scene.blocks:
        body.place_blocks(body.random_placements(np.random.default_rng(cfg.seed), 1)[0])
    senses = body.senses()
    info = write_look(run_dir, senses, world.perception.hand(senses), world.perception.objects(senses))
    print(json.dumps(info, indent=2))
    print(f"wrote {run_dir}/rgb.png, disparity.png, overlay.png, look.json")
    body.close()
    return info


def validate(argv: list[str]) -> None:
    """``pps-run --validate [overrides]``: check the whole run and the run directory; write nothing
    (no Hydra job is started, so no directory is made)."""
    from hydra import compose, initialize_config_dir

    from ppsframework.config import conf_dir, register_configs
    from ppsframework.curriculum import validate_run
    from ppsframework.plugin_manager import build_plugin_manager

    register_configs()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        try:
            cfg = compose(config_name="config", overrides=argv, return_hydra_config=True)
        except Exception as exc:
            _exit_on_hydra_error("pps-run", exc)
            raise
    run_dir = Path(str(cfg.hydra.run.dir))
    with open_dict(cfg):
        del cfg["hydra"]  # what a job sees: the run's own configuration
    try:
        lines = validate_run(cfg, run_dir, build_plugin_manager())
    except _user_errors() as exc:
        print(f"pps-run: {exc}", file=sys.stderr)
        raise SystemExit(2)
    print("\n".join(lines))


def _exit_on_hydra_error(prog: str, exc: Exception) -> None:
    """A Hydra or OmegaConf error of composition (an unknown option or key, a wrong type, an
    override that does not parse) as Hydra's own message, exit 2; anything else returns (a bug:
    its traceback is kept).  ``HYDRA_FULL_ERROR=1`` keeps every traceback, as Hydra does."""
    import os

    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    if not isinstance(exc, (HydraException, OmegaConfBaseException)) or os.environ.get("HYDRA_FULL_ERROR") == "1":
        return
    lines = [str(exc)]
    if isinstance(exc.__cause__, OmegaConfBaseException):
        lines.append(str(exc.__cause__))
    print(f"{prog}: " + "\n".join(lines), file=sys.stderr)
    raise SystemExit(2)


def _named_run_dir(argv: list[str]) -> Path | None:
    """The run directory a plain single run names (``hydra.run.dir=D``, no interpolation), or None
    (a sweep, a Hydra flag, a directory Hydra makes up)."""
    if any(a.startswith("-") for a in argv):
        return None
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        overrides = OverridesParser.create().parse_overrides(argv)
    except Exception:  # Hydra itself says what is wrong with it
        return None
    for o in overrides:
        if o.key_or_group == "hydra.run.dir" and not o.is_sweep_override():
            value = o.value()
            if isinstance(value, str) and "${" not in value:
                return Path(value)
    return None


def run_main() -> None:
    argv = sys.argv[1:]
    if "--validate" in argv:
        validate([a for a in argv if a != "--validate"])
        return
    from ppsframework.rundir import LockUnsupported, RunDirectoryInUse, lock_run_dir

    named = _named_run_dir(argv)
    if named is not None and named.is_dir():
        # refused before Hydra writes its files there (.hydra/, the log); the run keeps this lock
        try:
            lock_run_dir(named)
        except RunDirectoryInUse as exc:
            print(f"pps-run: {exc}", file=sys.stderr)
            raise SystemExit(2)
        except LockUnsupported:
            pass  # the run decides, with its configuration (resume.allow_unlocked)
    _hydra(run)
    if _REFUSED:
        print(f"pps-run: {len(_REFUSED)} job(s) of this sweep refused, their run directories in use: "
              + ", ".join(map(str, _REFUSED)), file=sys.stderr)
        raise SystemExit(2)


def look_main() -> None:
    _hydra(look)


def report_main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or argv[0].startswith("-"):
        print("usage: pps-report RUN_DIR   (rebuilds RUN_DIR/report.md from its records)", file=sys.stderr)
        raise SystemExit(2)
    from ppsframework.rundir import RunDirectoryError, read_run_file, writer

    run_dir = Path(argv[0])
    if not (run_dir / "summary.json").exists():
        print(f"pps-report: {run_dir}/summary.json not found; is {run_dir} a run directory?",
              file=sys.stderr)
        raise SystemExit(2)
    who = writer(run_dir)
    if who:
        print(f"pps-report: {run_dir} is being written now by {who}; the report shows the stages "
              "finished so far", file=sys.stderr)
    try:
        started = read_run_file(run_dir / "run.json", ("config",)) if (run_dir / "run.json").exists() else None
        damages = report_damages(run_dir, OmegaConf.create(started["config"]) if started else None)
        print(write_report(run_dir, damages=damages))
    except RunDirectoryError as exc:
        print(f"pps-report: {exc}", file=sys.stderr)
        raise SystemExit(2)
    for d in damages:
        print(f"pps-report: damaged: {d}", file=sys.stderr)
    if damages:
        raise SystemExit(1)


def plugins_main(argv: list[str] | None = None) -> None:
    """``pps-plugins``: every registered plugin; ``pps-plugins NAME``: that plugin's parameters."""
    import argparse

    from ppsframework.errors import UnknownPluginError
    from ppsframework.plugin_manager import build_plugin_manager, describe, describe_plugin

    ap = argparse.ArgumentParser(prog="pps-plugins", description="The registered bodies, perception "
                                 "backends, features and stages; with NAME, that plugin's parameters.")
    ap.add_argument("name", nargs="?", help="a plugin's name: show its parameters (type, default, "
                    "what is allowed, doc)")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    plugins = build_plugin_manager()
    if args.name is None:
        print(describe(plugins))
        return
    try:
        print(describe_plugin(plugins, args.name))
    except UnknownPluginError as exc:
        print(f"pps-plugins: {exc}", file=sys.stderr)
        raise SystemExit(2)


def seeds_main(argv: list[str] | None = None) -> None:
    """``pps-seeds RUN_DIR...``: several runs (e.g. the seeds of a Hydra multirun) side by side."""
    import argparse

    from ppsframework.rundir import RunDirectoryError, writer
    from ppsframework.seeds import find_runs, write_seeds_report

    ap = argparse.ArgumentParser(prog="pps-seeds", description="Runs of one curriculum side by side: "
                                 "each headline figure per run, mean, range and the paper's.")
    ap.add_argument("runs", nargs="+", type=Path,
                    help="run directories, or directories holding them at any depth (a Hydra sweep's)")
    ap.add_argument("--out", type=Path, default=None,
                    help="where seeds.md and figures/seeds.png go (default: the runs' common parent)")
    ap.add_argument("--unseen", default=None, metavar="STAGE[,STAGE...]",
                    help="the grasp stages on the test and eval placements pooled as the unseen figure "
                         "(default: grasp_test,grasp_eval), e.g. a practised policy's own")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    unseen = [x for x in (args.unseen or "").split(",") if x] or None
    try:
        found = find_runs(args.runs)
        if args.out is None:
            parents = {d.resolve().parent for d in found}
        out = args.out or (parents.pop() if len(parents) == 1 else Path("."))
        for d in found:
            who = writer(d)
            if who:
                print(f"pps-seeds: {d} is being written now by {who}; its figures are those of the "
                      "stages finished so far", file=sys.stderr)
        import shlex

        command = " ".join(["pps-seeds", *map(shlex.quote, sys.argv[1:] if argv is None else argv)])
        path = write_seeds_report(args.runs, out, unseen, command)
    except (FileNotFoundError, ValueError, RunDirectoryError) as e:
        print(f"pps-seeds: {e}", file=sys.stderr)
        raise SystemExit(2)
    print(path.read_text())
    print(f"wrote {path}")

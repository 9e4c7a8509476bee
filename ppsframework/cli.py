"""Console scripts.  Each Hydra main is a few lines that hand the composed config to a plain,
testable function; they write into Hydra's run directory (``hydra.run.dir=...``)."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

CONF_DIR = str(Path(__file__).resolve().parents[1] / "conf")


def _run_dir() -> Path:
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)


def _hydra(task):
    import hydra

    from ppsframework.config import register_configs

    register_configs()

    @hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
    def main(cfg: DictConfig):
        return task(cfg, _run_dir())

    return main()


def world_check(cfg: DictConfig, run_dir: Path) -> dict:
    """Build the configured world and exercise its senses and motion once; write the figures.

    This is what ``pps-run`` does until curriculum stages are configured.
    """
    from ppsframework.look import write_look
    from ppsframework.world import build_world

    t0 = time.perf_counter()
    world = build_world(cfg)
    body, per = world.body, world.perception
    body.hold_marker(True)
    body.reset_arm()
    senses = body.senses()
    t_start = time.perf_counter() - t0
    hand = per.hand(senses)
    rng = np.random.default_rng(cfg.seed)
    placements = body.random_placements(rng, 1) if world.scene.blocks else []
    info = write_look(run_dir / "look_rest", senses, hand, [])
    q = body.info.rest_q.copy()
    rejected, moved = 0, 0
    for _ in range(200):
        cand = q + rng.normal(0.0, 0.1 * body.info.ranges)
        if body.is_safe(cand):
            body.move_through([cand], 1.0)
            moved += 1
            break
        rejected += 1
    summary = {"stages": {"world_check": {
        "body": cfg.body.name, "perception": cfg.perception.name,
        "start_up_seconds": round(t_start, 2), "palm_visible_at_rest": hand is not None,
        "palm_px_at_rest": info["hand"]["palm_px"] if hand else 0,
        "safe_move_found": bool(moved), "rejections_before_safe_move": rejected,
        "placements_drawn": len(placements),
        "note": "curriculum stages (babble, reach, grasp) are not configured yet"}}}
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    write_report(run_dir)
    body.close()
    return summary


def write_report(run_dir: Path) -> Path:
    """``report.md`` from ``summary.json``: a table of every stage's figures."""
    summary = json.loads((Path(run_dir) / "summary.json").read_text())
    lines = ["# ppsframework run report", ""]
    for stage, figs in summary.get("stages", {}).items():
        lines += [f"## {stage}", "", "| figure | value |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in figs.items()]
        lines.append("")
    for png in sorted(Path(run_dir).rglob("*.png")):
        lines.append(f"![{png.stem}]({png.relative_to(run_dir)})")
    out = Path(run_dir) / "report.md"
    out.write_text("\n".join(lines) + "\n")
    return out


def look(cfg: DictConfig, run_dir: Path) -> dict:
    """``pps-look``: what the agent sees for the current config, as PNGs and numbers."""
    from ppsframework.look import write_look
    from ppsframework.world import build_world

    world = build_world(cfg)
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


def run_main() -> None:
    _hydra(world_check)


def look_main() -> None:
    _hydra(look)


def report_main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or argv[0].startswith("-"):
        print("usage: pps-report RUN_DIR   (rebuilds RUN_DIR/report.md from its records)", file=sys.stderr)
        raise SystemExit(2)
    run_dir = Path(argv[0])
    if not (run_dir / "summary.json").exists():
        print(f"pps-report: {run_dir}/summary.json not found; is {run_dir} a run directory?",
              file=sys.stderr)
        raise SystemExit(2)
    print(write_report(run_dir))


def plugins_main(argv: list[str] | None = None) -> None:
    from ppsframework.plugins import build_plugin_manager, describe

    print(describe(build_plugin_manager()))

"""The run's report: ``report.md`` from ``summary.json``, the records and the graph, with the
paper's figures beside the run's and every rate's 95% interval (``pps-report``, ``pps-seeds``)."""
from __future__ import annotations

import functools
from pathlib import Path

from omegaconf import ListConfig, OmegaConf


def write_report(run_dir: Path, plugins=None, damages: list | None = None) -> Path:
    """``report.md`` from ``summary.json``, the records and the graph: every stage's figures.
    ``damages``: what :func:`report_damages` found, when the caller already asked."""
    from ppsframework.curriculum import _stage_specs, stage_reports
    from ppsframework.plugin_manager import build_plugin_manager
    from ppsframework.rundir import read_run_file

    run_dir = Path(run_dir)
    plugins = plugins or build_plugin_manager()
    summary = read_run_file(run_dir / "summary.json", ("stages",))
    started = read_run_file(run_dir / "run.json", ("config",)) if (run_dir / "run.json").exists() else {}
    cfg = OmegaConf.create(started.get("config", {}))
    if "curriculum" in started.get("config", {}):
        add_paper_numbers(cfg)
    lines = ["# ppsframework run report", ""]
    if damages is None:
        damages = report_damages(run_dir, cfg if started else None)
    if damages:
        lines += ["**This run directory is damaged**: the figures below are drawn from what is on disk, "
                  "not from what the stages finished with.", "", *[f"* `{d}`" for d in damages], ""]
    if started:
        lines += [f"seed {cfg.get('seed')}, body {cfg.body.name}, perception {cfg.perception.name}, "
                  f"commit {started.get('commit', '?')}, machine {started.get('machine', '?')}, "
                  + (f"renderer {started['renderer']}, " if started.get("renderer") else "") +
                  f"started {started.get('started')}", ""]
        lines += headline(summary, _stage_specs(cfg))
    lines += ["## Every stage's figures", "", "| stage | figures |", "|---|---|"]
    for stage, figs in summary.get("stages", {}).items():
        flat = ", ".join(f"{k}={v}" for k, v in figs.items() if not isinstance(v, (dict, list)))
        lines.append(f"| {stage} | {flat} |")
    lines.append("")
    lines += stage_reports(run_dir, _stage_specs(cfg) if started else [], plugins)
    lines += trace_section(run_dir, [s["name"] for s in _stage_specs(cfg)] if started else [])
    out = run_dir / "report.md"
    out.write_text("\n".join(lines) + "\n")
    return out


def report_damages(run_dir: Path, cfg) -> list:
    """What :func:`ppsframework.rundir.inspect` finds wrong with the run's finished stages."""
    from ppsframework.curriculum import _stage_specs
    from ppsframework.rundir import inspect

    return inspect(run_dir, [s["name"] for s in _stage_specs(cfg)]) if cfg is not None else []


def add_paper_numbers(cfg) -> None:
    """The paper's numbers come from the curriculum files (they are not part of a run's
    configuration): from the file of the same stages if there is one, else, stage by stage, from
    the stage of the same name and type in paper.yaml or another file, so a run made before a
    curriculum file gained or lost a stage keeps its paper column."""
    from ppsframework.config import conf_dir, stage_specs
    from ppsframework.curriculum import as_current_type

    mine = stage_specs(cfg.curriculum)
    names = [s["name"] for s in mine]
    files = sorted((conf_dir() / "curriculum").glob("*.yaml"), key=lambda f: (f.stem != "paper", f.stem))
    exact, by_stage = None, {}
    for stages in _curricula_specs(tuple((str(f), f.stat().st_mtime_ns, f.stat().st_size) for f in files)):
        if exact is None and [s["name"] for s in stages] == names:
            exact = stages
        for s in stages:
            if s["paper"]:
                by_stage.setdefault((s["name"], s["type"]), s["paper"])
    held = cfg.curriculum.stages
    for k, spec in enumerate(mine):
        theirs = exact[k]["paper"] if exact is not None else None
        entry = held[k] if isinstance(held, ListConfig) else held[spec["name"]]
        entry["paper"] = theirs or by_stage.get((spec["name"], as_current_type(spec)["type"])) or {}


@functools.lru_cache(maxsize=2)
def _curricula_specs(files: tuple) -> tuple:
    """The stage specs of each curriculum file of ``files`` ((path, mtime, size), in order), as
    Hydra composes it: composed once a process, since ``pps-seeds`` asks for every run it reads
    (each composition merges the default's 40 stages, 0.1-0.2 s a file); a file changed since
    is composed again.  Read only."""
    from ppsframework.config import curriculum_file, stage_specs

    return tuple(stage_specs(curriculum_file(Path(path))) for path, _mtime, _size in files)


def headline(summary: dict, specs: list[dict]) -> list[str]:
    """The opening table: each stage's key figures beside the paper's."""
    rows = []
    for spec in specs:
        figs = summary.get("stages", {}).get(spec["name"])
        for key, paper in (spec.get("paper") or {}).items():
            mine = figs.get(key, "–") if figs else "(not run)"
            rows.append(f"| {spec['name']} | {key} | {format_figure(key, mine, (figs or {}).get('trials'))} "
                        f"| {format_figure(key, paper)} |")
    if not rows:
        return []
    return ["| stage | figure | this run (95% interval) | paper |", "|---|---|---|---|", *rows, "",
            "A rate's interval is the Wilson score interval over the stage's trials: a paper figure "
            "inside it is one this run cannot tell apart from its own.", ""]


def is_rate(key: str) -> bool:
    """Is the summary figure ``key`` a rate or probability (shown as a percentage)?"""
    return key.endswith("_rate") or key.startswith("reliability") or key.endswith("_p")


def format_figure(key: str, v, trials: int | None = None) -> str:
    """Rates and probabilities as percentages (with the 95% interval when the number of trials
    is given), everything else as it is."""
    from ppsframework.learning import wilson_interval

    if v is None:
        return "–"
    if isinstance(v, (int, float)) and not isinstance(v, bool) and is_rate(key):
        text = f"{100 * v:.1f}%"
        if isinstance(trials, int) and not isinstance(trials, bool) and trials > 0 and 0 <= v <= 1:
            lo, hi = wilson_interval(round(v * trials), trials)
            text += f" ({100 * lo:.0f}–{100 * hi:.0f})"
        return text
    return str(v)


#: The colour of a node in a drawn tick trace, by the last status it returned.
TRACE_COLOURS = {"S": "#4caf50", "F": "#e53935", "R": "#ffb300", "I": "#9e9e9e"}


def chosen_trace(run_dir: Path, names: list[str]) -> tuple[str, dict] | None:
    """The trial whose tree the report draws: in the last stage whose records have tick traces,
    its first grasp (by the agent's verdict), else its first trial whose tree failed, else its
    first trial.  (stage, record) or None."""
    from ppsframework.records import read_records
    from ppsframework.rundir import records_path

    for name in reversed(names):
        records = [r for r in read_records(records_path(run_dir, name)) if "trace" in r]
        if records:
            pick = next((r for r in records if (r.get("observed") or {}).get("outcome") == "grasp"), None) or \
                next((r for r in records if r.get("status") == "FAILURE"), None) or records[0]
            return name, pick
    return None


def draw_trace(trace: dict, title: str, path: Path) -> Path:
    """One trial's tree as it ran: each node indented by its depth, coloured by the last status it
    returned (green SUCCESS, red FAILURE, amber RUNNING when the tree ended, so halted), with its
    statuses tick by tick, run-length coded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nodes = trace["nodes"]
    fig, ax = plt.subplots(figsize=(9, 0.28 * len(nodes) + 0.9))
    for row, (depth, name, statuses) in enumerate(nodes):
        y = len(nodes) - row
        last = statuses.split(",")[-1][0]
        ax.text(0.02 + 0.03 * depth, y, name, va="center", fontsize=8,
                bbox=dict(boxstyle="round,pad=0.25", fc=TRACE_COLOURS.get(last, "white"), ec="none", alpha=0.85))
        ax.text(0.62, y, statuses, va="center", fontsize=7, family="monospace")
    ax.set_xlim(0, 1)
    ax.set_ylim(0.3, len(nodes) + 0.7)
    ax.axis("off")
    ax.set_title(title + f" ({trace['ticks']} ticks; S success, F failure, R running, *N in N ticks)", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def trace_section(run_dir: Path, names: list[str]) -> list[str]:
    """The report's drawing of one trial's tree as it ran (:func:`chosen_trace`)."""
    chosen = chosen_trace(run_dir, names)
    if chosen is None:
        return []
    name, rec = chosen
    outcome = (rec.get("observed") or {}).get("outcome", "?")
    rel = Path("figures") / f"trace_{name}_{rec.get('i', 0)}.png"
    draw_trace(rec["trace"], f"{name}, trial {rec.get('i')}: {rec.get('status')}, the agent's verdict {outcome}",
               run_dir / rel)
    return ["## One trial's tree, tick by tick", "",
            f"Trial {rec.get('i')} of {name} (status {rec.get('status')}, verdict {outcome}); every record holds "
            "its `trace` (docs/extending.md, \"Reading a trace\").", "", f"![the tree of {name} trial {rec.get('i')}]({rel})", ""]

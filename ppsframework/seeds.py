"""Several runs of the same curriculum side by side (one per seed, as a Hydra multirun writes
them): every headline figure per run, its mean and range, and the paper's, as a table and a
figure.  Reads only what the runs wrote (``run.json``, ``summary.json``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from omegaconf import OmegaConf


def load_run(run_dir: Path) -> dict:
    """A finished or partial run: its seed, stage specs (with the paper's numbers) and figures."""
    from ppsframework.report import add_paper_numbers
    from ppsframework.curriculum import _stage_specs
    from ppsframework.rundir import read_run_file

    run_dir = Path(run_dir)
    missing = [f for f in ("run.json", "summary.json") if not (run_dir / f).exists()]
    if missing:
        raise FileNotFoundError(f"{run_dir} is not a run directory (no {', '.join(missing)})")
    started = read_run_file(run_dir / "run.json", ("config",))
    cfg = OmegaConf.create(started.get("config", {}))
    if "curriculum" not in cfg:
        raise ValueError(f"{run_dir}/run.json has no curriculum in its config")
    add_paper_numbers(cfg)
    summary = read_run_file(run_dir / "summary.json", ("stages",))
    return {"dir": run_dir, "seed": cfg.get("seed"), "specs": _stage_specs(cfg),
            "stages": summary.get("stages", {}), "commit": started.get("commit", "?"),
            "renderer": started.get("renderer", "?"), "started": str(started.get("started", "?"))[:10],
            "overrides": _no_seed(started.get("overrides", [])),
            "edits": [{"commit": e.get("commit", "?"), "overrides": _no_seed(e.get("overrides", []))}
                      for e in started.get("edits", [])]}


def _no_seed(overrides: list[str]) -> list[str]:
    """The overrides a run directory was made with but its seed (the report names that apart)."""
    return [o for o in overrides if not o.startswith("seed=")]


def provenance(run: dict) -> str:
    """How a run directory was made: its commit and overrides, then each resume that changed its
    curriculum (the commit, and the overrides where the run recorded them)."""
    out = f"commit {run['commit']}" + (f"; overrides: {' '.join(run['overrides'])}" if run.get("overrides") else "")
    for e in run.get("edits", []):
        out += f"; then at {e['commit']}" + (f": {' '.join(e['overrides'])}" if e["overrides"] else "")
    return out


def find_runs(paths: list[Path]) -> list[Path]:
    """The run directories among ``paths`` and below them: a run directory (it has a
    ``run.json``) as it is, any other directory searched for run directories at any depth (a
    Hydra sweep's, whatever its jobs' subdirectories are called).  An error names a path with
    none."""
    out: list[Path] = []
    for path in map(Path, paths):
        if (path / "run.json").exists():
            found = [path]
        elif path.is_dir():
            found = sorted(p.parent for p in path.rglob("run.json"))
        else:
            raise FileNotFoundError(f"{path} does not exist")
        if not found:
            raise FileNotFoundError(f"{path} holds no run directory (no run.json in it or below it)")
        out += [f for f in found if f not in out]
    return out


def figure_rows(runs: list[dict]) -> list[dict]:
    """One row per (stage, figure) the curriculum pairs with a paper number: each run's value
    (None where the run has not got there), and the paper's.  The runs must share a curriculum."""
    first = runs[0]
    meant = _meanings([r["specs"] for r in runs]) if len(runs) > 1 else []
    for r, mine in zip(runs[1:], meant[1:]):
        names = ([s["name"] for s in first["specs"]], [s["name"] for s in r["specs"]])
        if names[0] != names[1]:
            raise ValueError(f"the runs have different curricula: {first['dir']} has stages "
                             f"{', '.join(names[0])}; {r['dir']} has {', '.join(names[1])}")
        for a, ma, mb in zip(first["specs"], meant[0], mine):
            if ma != mb:
                differ = {k: (ma["params"].get(k), mb["params"].get(k))
                          for k in sorted(set(ma["params"]) | set(mb["params"]))
                          if ma["params"].get(k) != mb["params"].get(k)}
                what = f"type {ma['type']} against {mb['type']}" if ma["type"] != mb["type"] else \
                    "; ".join(f"{k} = {x!r} against {y!r}" for k, (x, y) in differ.items())
                raise ValueError(f"the runs have different curricula: stage {a['name']!r} differs between "
                                 f"{first['dir']} and {r['dir']}: {what}")
    rows = []
    for spec in runs[0]["specs"]:
        for key, paper in (spec.get("paper") or {}).items():
            values = []
            for r in runs:
                v = (r["stages"].get(spec["name"]) or {}).get(key)
                values.append(float(v) if _number(v) else v)
            rows.append({"stage": spec["name"], "figure": key, "values": values, "paper": paper})
    return rows


def _meanings(curricula: list[list[dict]]) -> list[list[dict]]:
    """What each stage of each curriculum does (:func:`ppsframework.curriculum.stage_meanings`)."""
    from ppsframework.curriculum import stage_meanings
    from ppsframework.plugin_manager import build_plugin_manager

    plugins = build_plugin_manager()
    return [stage_meanings(specs, plugins) for specs in curricula]


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _cell(key: str, v) -> str:
    from ppsframework.report import format_figure, is_rate

    if isinstance(v, float) and not is_rate(key):
        v = int(v) if v.is_integer() else round(v, 2)
    return format_figure(key, v)


def table(runs: list[dict], rows: list[dict]) -> list[str]:
    head = " | ".join(f"seed {r['seed']}" for r in runs)
    lines = [f"| stage | figure | {head} | mean | range | paper |",
             "|---|---|" + "---|" * len(runs) + "---|---|---|"]
    for row in rows:
        got = [v for v in row["values"] if _number(v)]
        mean = _cell(row["figure"], float(np.mean(got))) if got else "–"
        span = f"{_cell(row['figure'], min(got))} – {_cell(row['figure'], max(got))}" if got else "–"
        if not got and row["values"] and all(v == row["values"][0] for v in row["values"]) \
                and row["values"][0] is not None:
            mean = str(row["values"][0])  # the same choice in every run
        cells = " | ".join(_cell(row["figure"], v) for v in row["values"])
        lines.append(f"| {row['stage']} | {row['figure']} | {cells} | {mean} | {span} | "
                     f"{_cell(row['figure'], row['paper'])} |")
    return lines


RATES = ("reliability_final", "reliability_true", "grasp_rate", "true_grasp_rate")

UNSEEN = ({"grasp_test_practised": "test", "grasp_eval_practised": "eval"}, {"grasp_test": "test", "grasp_eval": "eval"})
"""The stages whose grasps are the unseen figure, and the placements each must have grasped on:
the practised grasp's where a run has them (the default's last), else the fine-tuned grasp's."""


def check_unseen_stages(runs: list[dict], stages: list[str]) -> None:
    """Refuse, before anything is written, ``--unseen`` stages that are not grasp stages on the
    test or eval placements in every run (naming what the runs have that are)."""
    for run in runs:
        fit = sorted(n for n, s in run["stages"].items() if isinstance(s, dict) and "grasp_rate" in s
                     and s.get("placements") in ("test", "eval"))
        bad = [n for n in stages if n not in fit]
        if bad:
            raise ValueError(f"--unseen {','.join(bad)}: not a finished grasp stage on the test or eval placements "
                             f"of {run['dir']}; allowed: {', '.join(fit) or 'none'}")


def unseen_grasps(run: dict, stages: list[str] | None = None) -> dict:
    """A run's grasp trials on unseen placements, pooled over the test and eval placements'
    grasp of :data:`UNSEEN` (the practised grasp's where the run has it), or over the named
    ``stages`` (a policy's own, e.g. an experiment's practised grasp; see
    :func:`check_unseen_stages`): trials, the agent's grasps, ground truth's, and which stages
    they came from."""
    out = {"trials": 0, "grasp": 0, "true_grasp": 0, "stages": []}
    if stages:
        want = {n: ("test", "eval") for n in stages}
    else:
        ran = [u for u in UNSEEN if any("grasp_rate" in (run["stages"].get(n) or {}) for n in u)]
        want = {n: (p,) for n, p in (ran or UNSEEN)[0].items()}
    for name, summary in run["stages"].items():
        if (name in want and isinstance(summary, dict) and summary.get("placements") in want[name]
                and "grasp_rate" in summary):
            for key in ("trials", "grasp", "true_grasp"):
                out[key] += int(summary.get(key, 0))
            out["stages"].append(name)
    return out


def _rate(k: int, n: int) -> str:
    """k of n as a percentage with its 95% Wilson interval ("–" for no trials)."""
    from ppsframework.learning import wilson_interval

    if not n:
        return "–"
    lo, hi = wilson_interval(k, n)
    return f"{k / n:.1%} ({lo:.0%}–{hi:.0%})"


def unseen_table(runs: list[dict], stages: list[str] | None = None) -> list[str]:
    """Grasping on unseen placements (test + eval), per run and pooled over the runs, each rate
    with its 95% Wilson interval: the one number for "how well does it grasp a block it has
    never seen there"."""
    per = [unseen_grasps(r, stages) for r in runs]
    if not any(u["trials"] for u in per):
        return []

    def cell(k: int, n: int) -> str:
        return f"{_rate(k, n)} of {n}" if n else "–"

    stages = sorted({s for u in per for s in u["stages"]})
    head = " | ".join(f"seed {r['seed']}" for r in runs)
    lines = [f"## Grasping on unseen placements ({' + '.join(stages)})", "",
             "Pooled over the stages that grasp on the test and eval placements; 95% Wilson intervals.", "",
             f"| verdict | {head} | pooled |", "|---|" + "---|" * len(runs) + "---|"]
    total = sum(u["trials"] for u in per)
    for key, label in (("grasp", "grasp (agent)"), ("true_grasp", "held (ground truth)")):
        cells = " | ".join(cell(u[key], u["trials"]) for u in per)
        lines.append(f"| {label} | {cells} | {cell(sum(u[key] for u in per), total)} |")
    return lines + [""]


#: The headline rows (the paper's Reach and Grasp figures and the default's beyond them): a label,
#: and the stages whose trials it pools with the counts of the agent's verdict and of ground truth.
HEADLINE = (
    ("reach (1): random node, bump at the final node", ("reach_random",), "observed_bump_final", "true_bump"),
    ("reach (2): random candidate", ("reach_candidates",), "observed_bump_final", "true_bump"),
    ("reach (3): nearest candidate", ("reach_nearest",), "observed_bump_final", "true_bump"),
    ("reach (4): local Jacobian", ("reach_jacobian",), "observed_bump_final", "true_bump"),
    ("reach (5): + push-through, training placements", ("push_sweep",), "observed_bump_final", "true_bump"),
    ("reach (5): + push-through, unseen placements", ("reach_test",), "observed_bump_final", "true_bump"),
    ("grasp: cosine approach", ("grasp_cosine",), "grasp", "true_grasp"),
    ("grasp: + wrist", ("grasp_wrist",), "grasp", "true_grasp"),
    ("grasp: fine-tuned, training placements", ("fine_tune",), "grasp", "true_grasp"),
    ("grasp: fine-tuned, unseen placements", ("grasp_test", "grasp_eval"), "grasp", "true_grasp"),
    ("grasp: practised (beyond the paper), training placements", ("grasp_train_practised",), "grasp", "true_grasp"),
    ("grasp: practised, unseen placements", ("grasp_test_practised", "grasp_eval_practised"), "grasp", "true_grasp"),
)


def _pct(x: float) -> str:
    return f"{100 * x:.1f}".rstrip("0").rstrip(".") + "%"


def headline_table(runs: list[dict]) -> list[str]:
    """The headline figures (:data:`HEADLINE`) per seed, pooled over the seeds with the 95% Wilson
    interval of the pooled trials, the spread of the seeds, and the paper's: the agent's verdict,
    ground truth in brackets.  The README's results table."""
    from ppsframework.learning import wilson_interval

    paper = {spec["name"]: value for spec in runs[0]["specs"]
             for key, value in (spec.get("paper") or {}).items()
             if key in ("reliability_final", "grasp_rate") and value is not None}
    head = " | ".join(f"seed {r['seed']}" for r in runs)
    lines = [f"| method | paper | {head} | pooled (95% interval) | spread |",
             "|---|---|" + "---|" * len(runs) + "---|---|"]
    for label, stages, seen, true in HEADLINE:
        counts = [_counts(r, stages, seen, true) for r in runs]
        done = [c for c in counts if c]
        if not done:
            continue
        n, k, t = (sum(c[i] for c in done) for i in range(3))
        lo, hi = wilson_interval(k, n)
        rates = [c[1] / c[0] for c in done]
        theirs = next((paper[s] for s in stages if s in paper), None)
        cells = " | ".join(f"{_pct(c[1] / c[0])} ({_pct(c[2] / c[0])})" if c else "–" for c in counts)
        lines.append(f"| {label} | {_pct(theirs) if theirs is not None else '–'} | {cells} | "
                     f"{_pct(k / n)} ({_pct(t / n)}) [{lo:.0%}–{hi:.0%}] of {n} | "
                     f"{_pct(min(rates))}–{_pct(max(rates))} |")
    return lines


def verdicts_against_truth(run: dict) -> dict[str, int]:
    """Over the trials of the headline grasp stages (:data:`HEADLINE`) the run has recorded: how
    many, on how many the agent's grasp verdict is ground truth's (``agree``), and the two ways
    it is not: judged grasped but not held (``false_grasp``), held but not judged grasped
    (``missed_grasp``).  Read from the records (the summaries hold counts, not pairs)."""
    from ppsframework.records import read_records, trial_records
    from ppsframework.rundir import records_path

    out = {"trials": 0, "agree": 0, "false_grasp": 0, "missed_grasp": 0}
    for name in dict.fromkeys(n for _, stages, seen, _ in HEADLINE if seen == "grasp" for n in stages):
        path = records_path(Path(run["dir"]), name)
        if not path.exists():
            continue
        for r in trial_records(read_records(path)):
            agent, truth = r.observed.outcome == "grasp", bool(r.truth.grasp)
            out["trials"] += 1
            out["agree"] += agent == truth
            out["false_grasp"] += agent and not truth
            out["missed_grasp"] += truth and not agent
    return out


def verdict_table(runs: list[dict]) -> list[str]:
    """The agent's grasp verdict against ground truth, per run and pooled (:func:`verdicts_against_truth`)."""
    per = [verdicts_against_truth(r) for r in runs]
    if not any(v["trials"] for v in per):
        return []
    total = {k: sum(v[k] for v in per) for k in per[0]}
    head = " | ".join(f"seed {r['seed']}" for r in runs)
    lines = ["## The agent's grasp verdict against ground truth", "",
             "Every trial of the headline grasp stages; 95% Wilson intervals.", "",
             f"| | {head} | pooled |", "|---|" + "---|" * len(runs) + "---|"]
    for key, label in (("agree", "verdict = ground truth"), ("false_grasp", "judged grasped, not held"),
                       ("missed_grasp", "held, not judged grasped")):
        cells = " | ".join(_rate(v[key], v["trials"]) for v in per)
        lines.append(f"| {label} | {cells} | {_rate(total[key], total['trials'])} of {total['trials']} |")
    return lines + [""]


def _counts(run: dict, stages: tuple[str, ...], seen: str, true: str) -> tuple[int, int, int] | None:
    """(trials, the agent's count, ground truth's) over ``stages`` of ``run``; None where it has none."""
    got = [run["stages"][n] for n in stages
           if isinstance(run["stages"].get(n), dict) and run["stages"][n].get("trials") and seen in run["stages"][n]]
    if not got:
        return None
    return tuple(sum(int(g.get(k, 0)) for g in got) for k in ("trials", seen, true))


#: What the agent itself counted on the way to its grasp, stage by stage (no ground truth): a
#: label, the stage, the summary key, and whether more is better (a shortfall there is named).
OWN_TERMS = (
    ("Palmar bumps among the final reaches", "palmar_monitoring", "palmar_bumps_total", True),
    ("accidental grasps among them", "palmar_monitoring", "grasp", True),
    ("Palmar bumps the cosine table learned from", "learn_cosine", "palmar_bumps", True),
    ("grasps of the cosine approach (of 40)", "grasp_cosine", "grasp", True),
    ("grasps of the compared approaches (of 40)", "compare_approaches", "grasp", True),
    ("grasps of the kept approach and choice (of 40)", "compare_tie_breaks", "grasp", True),
    ("C(g_f, o) kept", "compare_tie_breaks", "rule_gf_o", False),
    ("wrist examples found", "wrist_search", "examples", True),
    ("grasps with the wrist (of 40)", "grasp_wrist", "grasp", True),
    ("final-motion limit learned (px)", "fine_tune", "final_motion_limit", False),
    ("grasps, fine-tuned (of 40)", "fine_tune", "grasp", True),
    ("grasps on the test placements (of 40)", "grasp_test", "grasp", True),
    ("grasps on the eval placements (of 120)", "grasp_eval", "grasp", True),
    ("practised grasps on the test placements (of 40)", "grasp_test_practised", "grasp", True),
    ("practised grasps on the eval placements (of 120)", "grasp_eval_practised", "grasp", True),
)


def round_openers(run: dict) -> dict[int, str]:
    """Each round of practice of a run's curriculum and the stage that opens it (its grasp)."""
    from ppsframework.config import round_openers as openers

    return openers((spec["name"], spec.get("round", 0)) for spec in run["specs"])


def rounds_run(run: dict) -> int | None:
    """How many rounds of practice a run began (its stages' ``round``); None where it has none
    finished or skipped."""
    done = [run["stages"].get(n) for n in round_openers(run).values()]
    if not any(isinstance(d, dict) for d in done):
        return None
    return sum(isinstance(d, dict) and not d.get("skipped") for d in done)


def rounds_table(runs: list[dict]) -> list[str]:
    """Each round of practice's own grasp rate per seed (its opening grasp on fresh placements:
    the agent's verdict, ground truth in brackets; "–" where the round was not begun): what the
    agent's decision to go on or stop was made from."""
    rounds = sorted({r for run in runs for r in round_openers(run)})
    if not rounds:
        return []

    def cell(run: dict, r: int) -> str:
        got = _counts(run, (round_openers(run).get(r, ""),), "grasp", "true_grasp")
        return f"{_pct(got[1] / got[0])} ({_pct(got[2] / got[0])})" if got else "–"

    lines = ["## Rounds of practice", "",
             "Each round's grasp on its own fresh placements: the agent's verdict, ground truth in "
             "brackets; – where the round was not begun.", "",
             "| seed | " + " | ".join(f"round {r}" for r in rounds) + " |", "|---|" + "---|" * len(rounds)]
    lines += [f"| {run['seed']} | " + " | ".join(cell(run, r) for r in rounds) + " |" for run in runs]
    return lines + [""]


def own_terms_table(runs: list[dict]) -> list[str]:
    """Each seed's own counts on the way to its grasp (:data:`OWN_TERMS`; the agent's verdicts,
    never ground truth), and for each seed the count where it falls furthest below the seeds'
    median: where a weak seed loses, in the agent's terms."""
    rows = []
    for label, stage, key, more in OWN_TERMS:
        values = [(r["stages"].get(stage) or {}).get(key) for r in runs]
        if any(v is not None for v in values):
            rows.append((label, values, more))
    rounds = [rounds_run(r) for r in runs]
    if any(rounds):
        at = next((k for k, row in enumerate(rows) if row[0].startswith("practised")), len(rows))
        from ppsframework.curriculum import ROUNDS_PATIENCE
        rows.insert(at, (f"rounds of practice begun (it stops after {ROUNDS_PATIENCE} in a row that grasp no more "
                         "than the best before them)", rounds, False))
    if not rows or len(runs) < 2:
        return []
    head = " | ".join(f"seed {r['seed']}" for r in runs)
    lines = ["## Where each seed stands, in the agent's own terms", "",
             "What the agent counted, stage by stage (its verdicts; no ground truth).", "",
             f"| count | {head} | median |", "|---|" + "---|" * len(runs) + "---|"]
    for label, values, _more in rows:
        got = [float(v) for v in values if _number(v)]
        med = _cell("", float(np.median(got))) if got else "–"
        lines.append(f"| {label} | {' | '.join('–' if v is None else _cell('', v) for v in values)} | {med} |")
    lines.append("")
    for k, r in enumerate(runs):
        worst = None
        for label, values, more in rows:
            got = [float(v) for v in values if _number(v)]
            v = values[k]
            if not more or not _number(v) or not got or np.median(got) <= 0:
                continue
            ratio = float(v) / float(np.median(got))
            if ratio < 1 and (worst is None or ratio < worst[0]):
                worst = (ratio, label, v, float(np.median(got)))
        if worst:
            lines.append(f"- seed {r['seed']}: furthest below the median at {worst[1]}: "
                         f"{_cell('', worst[2])} against {_cell('', worst[3])}.")
        else:
            lines.append(f"- seed {r['seed']}: at or above the median everywhere.")
    return lines + [""]


def generalisation_tables(runs: list[dict]) -> list[str]:
    """Every stage with a ``generalisation`` table (``grasp_objects``, ``practice_objects``,
    ``reach_objects``), pooled over the runs per object: trials, bumped (ground truth, and the
    agent's verdict) and, for a grasp's table, held (ground truth), the agent's grasps and the
    runs whose agent never judged it grasped."""
    lines: list[str] = []
    names = list(dict.fromkeys(n for r in runs for n, v in r["stages"].items()
                                  if isinstance(v, dict) and isinstance(v.get("generalisation"), dict)))
    for name in names:
        tables = [r["stages"].get(name, {}).get("generalisation") or {} for r in runs]
        objects = list(dict.fromkeys(o for t in tables for o in t))
        grasps = any("true_grasp" in row for t in tables for row in t.values())
        lines += [f"## {name}: per object, pooled over {sum(bool(t) for t in tables)} runs", "",
                  "| object | trials | bumped (ground truth) | bumped (agent) |"
                  + (" held (ground truth) | grasp (agent) | never grasped in |" if grasps else ""),
                  "|---|---|---|---|" + ("---|---|---|" if grasps else "")]
        for obj in objects:
            rows = [t[obj] for t in tables if obj in t]
            n = sum(int(x.get("trials", 0)) for x in rows)
            tot = {k: sum(int(x.get(k, 0)) for x in rows) for k in ("true_bump", "bump", "true_grasp", "grasp")}
            line = f"| {obj} | {n} | {_rate(tot['true_bump'], n)} | {_rate(tot['bump'], n)} |"
            if grasps:
                never = [str(r["seed"]) for r, t in zip(runs, tables) if obj in t and not t[obj].get("grasp")]
                line += (f" {_rate(tot['true_grasp'], n)} | {_rate(tot['grasp'], n)} | "
                         f"{', '.join('seed ' + x for x in never) or '–'} |")
            lines.append(line)
        lines.append("")
    return lines


def obstacle_table(runs: list[dict]) -> list[str]:
    """Every stage among obstacles (its summary counts ``obstacle_moved``), pooled over the runs:
    the target bumped, no obstacle moved, and both (ground truth)."""
    names = list(dict.fromkeys(n for r in runs for n, v in r["stages"].items()
                                  if isinstance(v, dict) and "obstacle_moved" in v))
    if not names:
        return []
    lines = ["## Among obstacles, pooled over the runs (ground truth)", "",
             "| stage | trials | target bumped | no obstacle moved | both | held |", "|---|---|---|---|---|---|"]
    for name in names:
        rows = [r["stages"][name] for r in runs if isinstance(r["stages"].get(name), dict)]
        n = sum(int(x.get("trials", 0)) for x in rows)
        bumped = sum(int(x.get("true_bump", 0)) for x in rows)
        clear = n - sum(int(x.get("obstacle_moved", 0)) for x in rows)
        both = sum(int(x.get("clean_bump", 0)) for x in rows)
        held = _rate(sum(int(x.get("true_grasp", 0)) for x in rows), n) if any("grasp_rate" in x for x in rows) else "–"
        lines.append(f"| {name} | {n} | {_rate(bumped, n)} | {_rate(clear, n)} | {_rate(both, n)} | {held} |")
    return lines + [""]


def plot(runs: list[dict], rows: list[dict], path: Path) -> Path | None:
    """Each reach and grasp stage's rate per run (dots), their mean (bar) and the paper's (red)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rates = [r for r in rows if r["figure"] in RATES and any(_number(v) for v in r["values"])]
    if not rates:
        return None
    fig, ax = plt.subplots(figsize=(max(6.0, 0.55 * len(rates) + 2), 4.2))
    x = np.arange(len(rates))
    for k, row in enumerate(rates):
        got = [v for v in row["values"] if _number(v)]
        ax.bar(k, 100 * np.mean(got), color="#9ecae1", width=0.7)
        ax.scatter([k] * len(got), [100 * v for v in got], color="#08519c", s=14, zorder=3)
        if isinstance(row["paper"], (int, float)):
            ax.scatter([k], [100 * row["paper"]], color="#cb181d", marker="_", s=400, zorder=4)
    ax.set_xticks(x, [f"{r['stage']}\n{r['figure']}" for r in rates], rotation=70, fontsize=7)
    ax.set_ylabel("% of 40 trials")
    ax.set_ylim(0, 105)
    ax.set_title(f"{len(runs)} runs: each seed (dots), mean (bar), the paper (red)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_rounds(runs: list[dict], path: Path) -> Path | None:
    """Each seed's rounds of practice: its rate round by round (the agent's verdict on each
    round's own fresh placements), a line per seed ending at the last round it began."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = []
    for run in runs:
        points = []
        for r, name in sorted(round_openers(run).items()):
            got = _counts(run, (name,), "grasp", "true_grasp")
            if got:
                points.append((r, 100 * got[1] / got[0]))
        if points:
            curves.append((run["seed"], points))
    if not curves:
        return None
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    for seed, points in curves:
        ax.plot(*zip(*points), marker="o", label=f"seed {seed}")
    ax.set_xlabel("round of practice")
    ax.set_ylabel("% of the round's placements grasped (agent)")
    ax.set_xticks(sorted({r for _, pts in curves for r, _ in pts}))
    ax.set_ylim(0, 100)
    ax.legend(fontsize=8)
    ax.set_title("Rounds of practice: each round's grasp rate, per seed")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_seeds_report(run_dirs: list[Path], out_dir: Path, unseen: list[str] | None = None,
                       command: str = "") -> Path:
    """``seeds.md`` (and ``figures/seeds.png``, with rounds of practice ``figures/rounds.png``)
    in ``out_dir`` for the given runs; ``unseen``
    names the stages pooled as the unseen figure (default: :data:`UNSEEN`);
    ``command``, the command that made it, is named in its header with the renderer and dates."""
    if not run_dirs:
        raise ValueError("no run directories given")
    run_dirs = find_runs(run_dirs)
    runs = sorted((load_run(d) for d in run_dirs), key=lambda r: (str(r["seed"]), str(r["dir"])))
    if unseen:
        check_unseen_stages(runs, unseen)
    rows = figure_rows(runs)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fig = plot(runs, rows, out_dir / "figures" / "seeds.png")
    rounds_fig = plot_rounds(runs, out_dir / "figures" / "rounds.png")
    renderers = sorted({r["renderer"] for r in runs})
    dates = sorted({r["started"] for r in runs})
    made = (f"Made by `{command}`; " if command else "") + \
        (f"renderer {renderers[0]} (every run)" if len(renderers) == 1 else "renderers differ, named per run") + \
        f"; runs started {dates[0]}" + (f" to {dates[-1]}" if len(dates) > 1 else "") + "."
    lines = ["# ppsframework: runs side by side", "", made, "",
             *[f"- seed {r['seed']}: `{r['dir']}` ({provenance(r)}"
               + (f"; renderer {r['renderer']}" if len(renderers) > 1 else "") + ")" for r in runs], "",
             "## Headline figures", "", "The agent's verdict, ground truth in brackets; pooled over the "
             "seeds' trials, with the 95% Wilson interval of the agent's.", "", *headline_table(runs), "",
             "## Every figure the paper gives", "", *table(runs, rows), "", *unseen_table(runs, unseen),
             *verdict_table(runs),
             *rounds_table(runs),
             *(["![each round's grasp rate per seed](figures/rounds.png)", ""] if rounds_fig else []),
             *own_terms_table(runs),
             *generalisation_tables(runs), *obstacle_table(runs)]
    if fig is not None:
        lines += ["![rates per seed](figures/seeds.png)", ""]
    out = out_dir / "seeds.md"
    out.write_text("\n".join(lines) + "\n")
    return out

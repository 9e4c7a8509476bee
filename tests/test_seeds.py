"""Runs side by side (``pps-seeds``): means, ranges and the paper's numbers from what the runs
wrote, and a Hydra multirun over seeds that writes one run directory per seed."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from ppsframework.config import curriculum_file
from ppsframework.seeds import write_seeds_report

BIN = Path(sys.executable).parent
CONF = Path(__file__).resolve().parents[1] / "conf"


def _fake_run(d: Path, seed: int, stages: dict, curriculum: str = "default") -> Path:
    """A run directory as pps-run leaves it: run.json (config) and summary.json (figures)."""
    cur = OmegaConf.to_container(curriculum_file(CONF / "curriculum" / f"{curriculum}.yaml"))
    for s in cur["stages"].values():
        s.pop("paper", None)  # a run's config does not carry the paper's numbers
    d.mkdir(parents=True)
    (d / "run.json").write_text(json.dumps({"config": {"seed": seed, "curriculum": cur}, "commit": "abc"}))
    (d / "summary.json").write_text(json.dumps({"stages": stages}))
    return d


def test_seeds_report_gives_each_run_mean_range_and_paper(tmp_path):
    a = _fake_run(tmp_path / "seed=0", 0, {"reach_jacobian": {"reliability_final": 0.9, "reliability_true": 0.95},
                                           "learn_nearest": {"feature": "f_c"},
                                           "grasp_test": {"grasp_rate": 0.3, "grasp": 12}})
    b = _fake_run(tmp_path / "seed=1", 1, {"reach_jacobian": {"reliability_final": 1.0, "reliability_true": 1.0},
                                           "learn_nearest": {"feature": "f_c"}})
    out = write_seeds_report([b, a], tmp_path)
    text = out.read_text()
    assert "| reach_jacobian | reliability_final | 90.0% | 100.0% | 95.0% | 90.0% – 100.0% | 100.0% |" in text
    assert "| learn_nearest | feature | f_c | f_c | f_c | – | f_c |" in text, "a choice shared by every run"
    assert "| grasp_test | grasp | 12 | – | 12 | 12 – 12 | 19 |" in text, "a run that has not got there"
    assert (tmp_path / "figures" / "seeds.png").stat().st_size > 0


def test_seeds_report_without_paper_numbers_still_writes_its_table(tmp_path):
    """Runs whose stages match no curriculum file get no paper column values and no figure;
    the report still goes into the (new) output folder."""
    a = _fake_run(tmp_path / "a", 0, {"babble": {"nodes": 30}}, "babble")
    run = json.loads((a / "run.json").read_text())
    stages = run["config"]["curriculum"]["stages"]
    stages["my_babble"] = stages.pop("babble")
    (a / "run.json").write_text(json.dumps(run))
    out = write_seeds_report([a], tmp_path / "new" / "out")
    assert out.exists() and "seed 0" in out.read_text()
    assert not (tmp_path / "new" / "out" / "figures").exists()


def test_a_run_from_an_older_curriculum_keeps_the_papers_numbers(tmp_path):
    """A run whose stages no longer match any curriculum file (here: the default protocol
    without compare_approaches) takes each stage's paper numbers from the stage of the same name
    and type; a stage no file knows gets none."""
    a = _fake_run(tmp_path / "old", 0, {"reach_jacobian": {"reliability_final": 0.9},
                                        "mine": {"grasp": 3}})
    run = json.loads((a / "run.json").read_text())
    stages = run["config"]["curriculum"]["stages"]
    del stages["compare_approaches"]
    stages["mine"] = {"type": "trials", "params": {"skill": "grasp"}}
    stages["reach_jacobian"] = {"type": "reach", "params": {"selection": "nearest", "jacobian": True}}  # a type since retired
    (a / "run.json").write_text(json.dumps(run))
    text = write_seeds_report([a], tmp_path / "out").read_text()
    assert "| reach_jacobian | reliability_final | 90.0% | 90.0% | 90.0% – 90.0% | 100.0% |" in text
    assert "| mine |" not in text, "a stage without paper numbers has no headline row"


def test_seeds_finds_the_runs_below_a_sweep_directory_whatever_their_names(tmp_path):
    from ppsframework.seeds import find_runs

    a = _fake_run(tmp_path / "sweep" / "curriculum=tiny,seed=0", 0, {})
    b = _fake_run(tmp_path / "sweep" / "nested" / "1", 1, {})
    c = _fake_run(tmp_path / "lone", 2, {})
    assert find_runs([tmp_path / "sweep", c, a]) == [a, b, c], "each run once, in the order found"
    (tmp_path / "nothing").mkdir()
    with pytest.raises(FileNotFoundError, match="holds no run directory"):
        find_runs([tmp_path / "nothing"])


def test_seeds_report_rejects_mixed_curricula_and_non_runs(tmp_path):
    a = _fake_run(tmp_path / "a", 0, {}, "default")
    b = _fake_run(tmp_path / "b", 1, {}, "quick")
    with pytest.raises(ValueError, match=r"different curricula: stage 'babble' differs between .*: "
                                         r"densify_factor = 1\.0 against 1\.5; nodes = 3000 against 300"):
        write_seeds_report([a, b], tmp_path)
    # a config that spells out what the wiring and the defaults give anyway means the same curriculum
    c = _fake_run(tmp_path / "c", 2, {}, "default")
    started = json.loads((c / "run.json").read_text())
    stages = started["config"]["curriculum"]["stages"]
    stages["learn_intersection"]["params"] = {"from_stage": "observe_bumps", "detector_from": "observe_bumps"}
    stages["grasp_wrist"]["params"]["approach_from"] = "compare_tie_breaks"
    (c / "run.json").write_text(json.dumps(started))
    write_seeds_report([a, c], tmp_path)
    stages["grasp_wrist"]["params"]["approach_from"] = "learn_cosine"  # not what the wiring gives
    (c / "run.json").write_text(json.dumps(started))
    with pytest.raises(ValueError, match=r"stage 'grasp_wrist' differs .*: approach_from = 'compare_tie_breaks' "
                                         r"against 'learn_cosine'"):
        write_seeds_report([a, c], tmp_path)
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="holds no run directory"):
        write_seeds_report([tmp_path / "empty"], tmp_path)
    (tmp_path / "half" / "run").mkdir(parents=True)
    (tmp_path / "half" / "run" / "run.json").write_text("{}")
    with pytest.raises(FileNotFoundError, match="not a run directory .no summary.json"):
        write_seeds_report([tmp_path / "half"], tmp_path)
    out = subprocess.run([str(BIN / "pps-seeds"), str(tmp_path / "empty")], capture_output=True, text=True)
    assert out.returncode == 2 and "pps-seeds: " in out.stderr and "holds no run directory" in out.stderr


@pytest.mark.slow
def test_multirun_over_seeds_with_the_joblib_launcher_then_seeds_report(tmp_path):
    sweep = tmp_path / "sweep"
    cmd = [str(BIN / "pps-run"), "-m", "seed=0,1", "curriculum=babble", "curriculum.stages.babble.params.nodes=25",
           "parallel.workers=1", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={sweep}"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    runs = sorted(p.parent for p in sweep.glob("*/summary.json"))
    assert [r.name for r in runs] == ["curriculum.stages.babble.params.nodes=25,curriculum=babble,seed=0",
                                      "curriculum.stages.babble.params.nodes=25,curriculum=babble,seed=1"]
    assert [json.loads((r / "run.json").read_text())["config"]["seed"] for r in runs] == [0, 1]
    graphs = [(r / "graph.npz").read_bytes() for r in runs]
    assert graphs[0] != graphs[1], "each seed babbles its own graph"
    rep = subprocess.run([str(BIN / "pps-seeds"), str(sweep)], capture_output=True, text=True)
    assert rep.returncode == 0, rep.stderr
    text = (sweep / "seeds.md").read_text()
    assert "| babble | nodes | 25 | 25 | 25 | 25 – 25 | 3000 |" in text, "the sweep's runs found below it"
    assert "overrides: curriculum=babble curriculum.stages.babble.params.nodes=25" in text
    # an interrupted sweep: seed 1 lost its checkpoint and half its records; the same command resumes
    done = (runs[0] / "graph.npz").stat().st_mtime_ns
    log = runs[1] / "records" / "babble.jsonl"
    lines = log.read_text().splitlines(keepends=True)
    log.write_text("".join(lines[:len(lines) // 2]))
    (runs[1] / "checkpoints" / "babble.json").unlink()
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr[-2000:]
    assert (runs[0] / "graph.npz").stat().st_mtime_ns == done, "a finished job is left as it is"
    assert (runs[1] / "graph.npz").read_bytes() == graphs[1], "the other resumed to the same graph"
    assert len(log.read_text().splitlines()) == len(lines)


@pytest.mark.slow
def test_a_sweep_runs_on_the_submitit_launcher(tmp_path):
    """The SLURM launcher's local twin (hydra-submitit-launcher's submitit_local) runs a job."""
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    sweep = tmp_path / "sweep"
    out = subprocess.run([str(BIN / "pps-run"), "-m", "seed=3", "curriculum=babble",
                          "curriculum.stages.babble.params.nodes=15", "parallel.workers=1",
                          "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=10",
                          f"hydra.sweep.dir={sweep}"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    runs = [p.parent for p in sweep.rglob("summary.json")]
    assert len(runs) == 1 and json.loads((runs[0] / "run.json").read_text())["config"]["seed"] == 3


def test_unseen_grasping_pools_test_and_eval_placements_with_intervals(tmp_path):
    """grasp_test (40) and grasp_eval (120) are one unseen figure per seed and pooled over the
    seeds, with 95% intervals; an evaluation on other objects and training stages are not."""
    def unseen(test, eval_, true_eval):
        return {"grasp_test": {"placements": "test", "grasp_rate": test / 40, "trials": 40, "grasp": test,
                               "true_grasp": test},
                "grasp_eval": {"placements": "eval", "grasp_rate": eval_ / 120, "trials": 120, "grasp": eval_,
                               "true_grasp": true_eval},
                "fine_tune": {"placements": "train", "grasp_rate": 1.0, "trials": 40, "grasp": 40, "true_grasp": 40},
                "grasp_objects": {"placements": "eval", "grasp_rate": 0.5, "trials": 80, "grasp": 40,
                                  "true_grasp": 40, "generalisation": {}}}
    a = _fake_run(tmp_path / "seed=0", 0, unseen(30, 90, 91))
    b = _fake_run(tmp_path / "seed=1", 1, unseen(20, 60, 60))
    text = write_seeds_report([a, b], tmp_path).read_text()
    assert "## Grasping on unseen placements (grasp_eval + grasp_test)" in text
    # seed 0: 120 of 160 = 75% (68%-81%); pooled: 200 of 320 = 62.5%
    assert "| grasp (agent) | 75.0% (68%–81%) of 160 | 50.0% (42%–58%) of 160 | 62.5% (57%–68%) of 320 |" in text
    assert "| held (ground truth) | 75.6% " in text


def test_unseen_stages_can_be_named_and_bad_names_are_refused_before_writing(tmp_path):
    """--unseen pools the named stages (a practised policy's) instead of grasp_test and
    grasp_eval; a stage that is not a grasp on the test or eval placements is refused, naming
    the stages that are, and nothing is written."""
    from ppsframework.cli import seeds_main

    def stages(test, eval_, test2, eval2):
        def grasp(place, n, k):
            return {"placements": place, "grasp_rate": k / n, "trials": n, "grasp": k, "true_grasp": k}
        return {"grasp_test": grasp("test", 40, test), "grasp_eval": grasp("eval", 120, eval_),
                "grasp_test_near": grasp("test", 40, test2), "grasp_eval_near": grasp("eval", 120, eval2),
                "grasp_practice": grasp("practice", 80, 60)}

    a = _fake_run(tmp_path / "seed=0", 0, stages(20, 60, 30, 90))
    text = write_seeds_report([a], tmp_path, ["grasp_test_near", "grasp_eval_near"]).read_text()
    assert "## Grasping on unseen placements (grasp_eval_near + grasp_test_near)" in text
    assert "| grasp (agent) | 75.0% (68%–81%) of 160 | 75.0% (68%–81%) of 160 |" in text
    (tmp_path / "seeds.md").unlink()
    for bad in ("grasp_practice", "grasp_nope"):
        with pytest.raises(SystemExit) as e:
            seeds_main([str(a), "--out", str(tmp_path), "--unseen", f"grasp_test_near,{bad}"])
        assert e.value.code == 2
    assert not (tmp_path / "seeds.md").exists()
    with pytest.raises(ValueError, match=r"--unseen grasp_practice: .*allowed: grasp_eval, grasp_eval_near, "
                                         r"grasp_test, grasp_test_near"):
        write_seeds_report([a], tmp_path, ["grasp_practice"])


def test_generalisation_and_obstacle_figures_are_pooled_over_the_runs(tmp_path):
    """A stage's per-object table and a stage among obstacles are summed over the runs, each rate
    with its interval; an object the agent never judged grasped names the runs."""
    def run(seed, g6, moved):
        gen = {"block_3cm": {"trials": 40, "bump": 38, "true_bump": 39, "true_grasp": 30, "grasp": 30},
               "block_6cm": {"trials": 40, "bump": 36, "true_bump": 35, "true_grasp": 1, "grasp": g6}}
        reach = {"block_6cm": {"trials": 40, "bump_final": 30, "bump": 38 - seed, "true_bump": 39}}  # 75 of 80
        return {"grasp_objects": {"trials": 80, "grasp_rate": 0.4, "placements": "eval", "generalisation": gen},
                "reach_objects": {"trials": 40, "placements": "eval", "generalisation": reach},
                "reach_avoiding": {"trials": 40, "true_bump": 38, "obstacle_moved": moved, "clean_bump": 36},
                "grasp_among": {"trials": 40, "true_bump": 37, "obstacle_moved": 2, "clean_bump": 35,
                                "grasp_rate": 0.5, "true_grasp": 20}}

    a = _fake_run(tmp_path / "seed=0", 0, run(0, 0, 4))
    b = _fake_run(tmp_path / "seed=1", 1, run(1, 2, 2))
    text = write_seeds_report([a, b], tmp_path).read_text()
    assert "## grasp_objects: per object, pooled over 2 runs" in text
    assert "| block_3cm | 80 | 97.5% (91%–99%) | 95.0% (88%–98%) | 75.0% (65%–83%) | 75.0% (65%–83%) | – |" in text
    assert "| block_6cm | 80 | 87.5% (78%–93%) | 90.0% (81%–95%) | 2.5% (1%–9%) | 2.5% (1%–9%) | seed 0 |" in text
    # a reach's table has no grasp columns (no run "never grasped" what it only reached)
    reach = text.split("## reach_objects: per object, pooled over 2 runs")[1].split("##")[0]
    assert "| object | trials | bumped (ground truth) | bumped (agent) |\n" in reach
    assert "| block_6cm | 80 | 97.5% (91%–99%) | 93.8% (86%–97%) |\n" in reach
    # 80 reaches, 6 moved an obstacle: 74 clear; the grasp among them also reports the held
    assert "| reach_avoiding | 80 | 95.0% (88%–98%) | 92.5% (85%–97%) | 90.0% (81%–95%) | – |" in text
    assert "| grasp_among | 80 | 92.5% (85%–97%) | 95.0% (88%–98%) | 87.5% (78%–93%) | 50.0% (39%–61%) |" in text


def test_seeds_report_names_its_command_renderer_and_dates_once(tmp_path):
    runs = []
    for seed, renderer in ((0, "mesa 25"), (1, "mesa 25")):
        d = _fake_run(tmp_path / f"seed={seed}", seed, {"grasp_test": {"grasp_rate": 0.5, "grasp": 20}})
        started = json.loads((d / "run.json").read_text())
        (d / "run.json").write_text(json.dumps({**started, "renderer": renderer,
                                                "started": f"2026-12-2{seed}T10:00:00"}))
        runs.append(d)
    text = write_seeds_report(runs, tmp_path, command="pps-seeds seed=0 seed=1").read_text()
    assert "Made by `pps-seeds seed=0 seed=1`; renderer mesa 25 (every run); runs started 2026-12-20 to " \
           "2026-12-21." in text
    assert text.count("mesa 25") == 1
    (runs[1] / "run.json").write_text(json.dumps({**json.loads((runs[1] / "run.json").read_text()),
                                                  "renderer": "swiftshader"}))
    text = write_seeds_report(runs, tmp_path).read_text()
    assert "renderers differ, named per run" in text and "; renderer swiftshader)" in text


def test_the_headline_table_pools_each_method_over_the_seeds_with_its_interval_and_spread(tmp_path):
    """One row per headline method: each seed's agent verdict (ground truth in brackets), the
    pooled rate over every seed's trials with its 95% interval, the spread, and the paper's;
    the unseen row pools grasp_test and grasp_eval."""
    def stages(reach, test, eval_):
        return {"reach_jacobian": {"trials": 40, "observed_bump_final": reach, "true_bump": reach - 1},
                "grasp_test": {"placements": "test", "trials": 40, "grasp": test, "true_grasp": test},
                "grasp_eval": {"placements": "eval", "trials": 120, "grasp": eval_, "true_grasp": eval_}}
    a = _fake_run(tmp_path / "seed=0", 0, stages(40, 30, 90))
    b = _fake_run(tmp_path / "seed=1", 1, stages(30, 10, 50))
    text = write_seeds_report([a, b], tmp_path).read_text()
    assert "| reach (4): local Jacobian | 100% | 100% (97.5%) | 75% (72.5%) | 87.5% (85%) [78%–93%] of 80 | " \
           "75%–100% |" in text
    # seed 0: 120 of 160; seed 1: 60 of 160; pooled 180 of 320 = 56.25%
    assert "| grasp: fine-tuned, unseen placements | 47.5% | 75% (75%) | 37.5% (37.5%) | 56.2% (56.2%) " \
           "[51%–62%] of 320 | 37.5%–75% |" in text
    assert "reach (1)" not in text.split("## Every figure")[0], "a method no run has is left out"


def test_the_agents_own_terms_name_where_a_seed_falls_furthest_below_the_median(tmp_path):
    def stages(palmar, examples, test):
        return {"palmar_monitoring": {"palmar_bumps_total": palmar, "grasp": 1},
                "wrist_search": {"examples": examples}, "grasp_test": {"grasp": test, "trials": 40}}
    runs = [_fake_run(tmp_path / f"seed={k}", k, stages(*v))
            for k, v in enumerate([(6, 30, 30), (5, 34, 28), (6, 4, 12)])]
    text = write_seeds_report(runs, tmp_path).read_text()
    assert "| wrist examples found | 30 | 34 | 4 | 30 |" in text
    assert "- seed 2: furthest below the median at wrist examples found: 4 against 30." in text
    assert "- seed 0: at or above the median everywhere." in text
    assert "true" not in text.split("in the agent's own terms")[1].split("- seed")[0], "no ground truth"


def test_the_practised_grasp_is_the_unseen_figure_where_a_run_has_it_and_rounds_are_counted(tmp_path):
    def grasp(placements, n, k):
        return {"placements": placements, "grasp_rate": k / n, "trials": n, "grasp": k, "true_grasp": k}

    def stages(practised, rounds):
        out = {"grasp_test": grasp("test", 40, 10), "grasp_eval": grasp("eval", 120, 30)}
        for r in range(1, 7):
            out["grasp_practice" + (str(r) if r > 1 else "")] = (
                grasp("practice", 80, 40) if r <= rounds else {"skipped": "the practice stopped improving"})
        if practised:
            out |= {"grasp_test_practised": grasp("test", 40, 30), "grasp_eval_practised": grasp("eval", 120, 90)}
        return out

    a = _fake_run(tmp_path / "seed=0", 0, stages(True, 3))
    b = _fake_run(tmp_path / "seed=1", 1, stages(True, 6))
    text = write_seeds_report([a, b], tmp_path).read_text()
    assert "## Grasping on unseen placements (grasp_eval_practised + grasp_test_practised)" in text
    assert "| grasp: practised, unseen placements | – | 75% (75%) | 75% (75%) | 75% (75%) [" in text
    assert "| grasp: fine-tuned, unseen placements | 47.5% | 25% (25%) | 25% (25%) | 25% (25%) [" in text
    assert "| rounds of practice begun (it stops after 3 in a row that grasp no more than the best before them) | 3 | 6 | 4.5 |" in text
    assert "| seed | round 1 | round 2 | round 3 | round 4 | round 5 | round 6 |" in text
    assert "| 0 | 50% (50%) | 50% (50%) | 50% (50%) | – | – | – |" in text, "rounds not begun"
    assert "![each round's grasp rate per seed](figures/rounds.png)" in text
    assert (tmp_path / "figures" / "rounds.png").stat().st_size > 0
    c = _fake_run(tmp_path / "older" / "seed=0", 0, stages(False, 0))  # a run from before the rounds
    assert "(grasp_eval + grasp_test)" in write_seeds_report([c], tmp_path / "older").read_text()
    assert not (tmp_path / "older" / "figures" / "rounds.png").exists(), "no rounds, no rounds figure"


def test_the_agents_grasp_verdict_is_set_against_ground_truth_trial_by_trial(tmp_path):
    from ppsframework.records import Observed, TrialRecord, Truth

    def records(d: Path, stage: str, pairs):  # (agent judged grasped, ground truth held) per trial
        (d / "records").mkdir(exist_ok=True)
        lines = [TrialRecord(i, [[0.7, 0.0]], 1.0, "SUCCESS", None, {}, None, None, {}, None,
                             Observed(grasp=a, outcome="grasp" if a else "bump"), Truth(grasp=t)).to_json()
                 for i, (a, t) in enumerate(pairs)]
        (d / "records" / f"{stage}.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))

    a = _fake_run(tmp_path / "seed=0", 0, {"grasp_test": {"trials": 4, "grasp": 2, "true_grasp": 2}})
    records(a, "grasp_test", [(True, True), (True, False), (False, True), (False, False)])
    records(a, "grasp_eval", [(True, True)] * 6)
    records(a, "reach_test", [(False, True)] * 5)  # not a grasp stage: not counted
    b = _fake_run(tmp_path / "seed=1", 1, {})
    text = write_seeds_report([a, b], tmp_path / "out").read_text()
    rows = {line.split("|")[1].strip(): line for line in text.splitlines() if line.startswith("| ")}
    assert "80.0% (49%–94%) | – | 80.0% (49%–94%) of 10 |" in rows["verdict = ground truth"]
    assert rows["judged grasped, not held"].count("10.0%") == 2
    assert rows["held, not judged grasped"].count("10.0%") == 2

"""Shared fixtures.  One simulated world per test process: the first picture compiles shaders."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"


@pytest.fixture(autouse=True)
def _clean_globals():
    """Hydra's global instance and py_trees' blackboard never leak between tests."""
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    yield
    GlobalHydra.instance().clear()
    try:
        import py_trees

        py_trees.blackboard.Blackboard.clear()
    except Exception:  # pragma: no cover - py_trees absent
        pass


def compose(overrides=()):
    from hydra import compose as hydra_compose, initialize_config_dir

    from ppsframework.config import register_configs

    register_configs()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return hydra_compose(config_name="config", overrides=list(overrides))


@pytest.fixture(scope="session")
def world():
    """The default world (Baxter, colour perception, three blocks), built once."""
    from hydra.core.global_hydra import GlobalHydra

    from ppsframework.world import build_world

    GlobalHydra.instance().clear()
    cfg = compose()
    GlobalHydra.instance().clear()
    w = build_world(cfg)
    yield w
    w.body.close()


@pytest.fixture
def body(world):
    b = world.body
    b.place_blocks(None)
    b.hold_marker(False)
    b.reset_arm()
    yield b
    b.place_blocks(None)
    b.hold_marker(False)
    b.reset_arm()


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


def _tiny_root(config) -> Path:
    """Where the session's tiny run goes: a directory the pytest-xdist processes share (the
    parent of each one's temporary directory), or this process's own without xdist."""
    factory = config._tmp_path_factory
    if hasattr(config, "workerinput"):
        root = factory.getbasetemp().parent / "tiny"
    else:
        root = factory.getbasetemp() / "tiny"
    root.mkdir(exist_ok=True)
    return root


def _make_tiny_run(root: Path) -> Path | str:
    """The tiny curriculum run into ``root``/a unless it is made already, and its directory; what
    the run printed on stderr if it failed.  Under a lock, so that a second process waits for the
    first's run and reads it."""
    import fcntl
    import subprocess
    import sys

    d = root / "a"
    with open(root / "made.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (root / "made").exists():
            proc = subprocess.Popen([str(Path(sys.executable).parent / "pps-run"), f"hydra.run.dir={d}",
                                     "curriculum=tiny"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            _RUNNING.append(proc)
            _, err = proc.communicate(timeout=900)
            if proc.returncode != 0:
                return err
            (root / "made").write_text("")
    return d


_RUNNING: list = []  # the tiny run while it is being made (stopped if the session ends first)


def pytest_unconfigure(config):
    for proc in _RUNNING:
        if proc.poll() is None:
            proc.kill()


@pytest.fixture(scope="session")
def tiny_run(request):
    """The tiny curriculum run once for the session (default config), for the tests that compare
    other runs' records with it: begun at collection (:func:`pytest_collection_modifyitems`) while
    the first tests run, and shared by the pytest-xdist processes."""
    made = _make_tiny_run(_tiny_root(request.config))
    assert isinstance(made, Path), made
    return made


def appended_to_tiny_run(tiny_run: Path, run_dir: Path, stages: dict):
    """A copy of the tiny run at ``run_dir`` with ``stages`` (name -> {type, params}) appended to
    its curriculum, and a function that runs (or resumes) it and returns the summary: on a
    finished run only the new stages run."""
    import shutil

    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from ppsframework.curriculum import run_curriculum
    from ppsframework.plugin_manager import build_plugin_manager
    from ppsframework.world import build_world

    shutil.copytree(tiny_run, run_dir)
    GlobalHydra.instance().clear()
    cfg = compose(["curriculum=tiny"])
    GlobalHydra.instance().clear()
    cfg.curriculum.stages = {**OmegaConf.to_container(cfg.curriculum.stages), **stages}
    cfg.curriculum.order = [*cfg.curriculum.order, *stages]  # tiny runs the stages its order names
    plugins = build_plugin_manager()
    holder = {}

    def make_world():
        holder["w"] = build_world(cfg, plugins)
        return holder["w"]

    def run(check=None):
        """Run; ``check(world)`` sees the world before it is closed."""
        try:
            out = run_curriculum(cfg, run_dir, plugins, make_world, log=lambda m: None)
            if check is not None:
                check(holder["w"])
            return out
        finally:
            if "w" in holder:
                holder.pop("w").body.close()

    return run


@pytest.hookimpl(trylast=True)  # after -m and -k have left out what they leave out
def pytest_collection_modifyitems(config, items):
    """The tests marked ``slow`` (the end-to-end runs, up to a minute and a half each) go first,
    those that need the session's tiny run after the others, and the tiny run is begun now in
    the background (by the first pytest-xdist process only, or this one without xdist), so that
    it is made while the first tests run and the two processes finish together rather than one
    running a long test alone at the end."""
    import threading

    def tiny(item):
        return "tiny_run" in getattr(item, "fixturenames", ())

    items.sort(key=lambda item: (item.get_closest_marker("slow") is None, tiny(item)))
    first = getattr(config, "workerinput", {}).get("workerid", "gw0") == "gw0"
    if first and not config.option.collectonly and any(tiny(item) for item in items):
        threading.Thread(target=_make_tiny_run, args=(_tiny_root(config),), daemon=True).start()

"""The set-up: the system packages it names, the apt mirror it derives, the pinned versions, and
ppsframework installed as a wheel (not editable) running from another directory."""
from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _load_script(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _system_packages() -> list[str]:
    text = (ROOT / "scripts" / "bootstrap.sh").read_text()
    block = re.search(r"^SYSTEM_PACKAGES=\((.*?)^\)", text, re.S | re.M).group(1)
    return [line.split("#")[0].strip() for line in block.splitlines() if line.split("#")[0].strip()]


def test_readme_names_every_system_package_the_setup_installs():
    packages = _system_packages()
    assert "libegl1" in packages and "libgl1" in packages and "mesa-vulkan-drivers" in packages
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Set-up", 1)[1].split("\n## ", 1)[0]
    missing = [p for p in packages if f"`{p}`" not in section]
    assert not missing, f"README's Set-up section does not name: {missing}"


def test_mirror_is_read_from_both_source_formats(tmp_path):
    mirror = _load_script("debian_mirror")
    deb822 = tmp_path / "debian.sources"
    deb822.write_text(
        "Types: deb\nURIs: http://10.0.0.1:3142/debian-security\nSuites: bookworm-security\n"
        "Components: main\n\n"
        "Enabled: no\nTypes: deb\nURIs: http://disabled.example/debian\nSuites: bookworm\n"
        "Components: main\n\n"
        "# a local proxy\nTypes: deb deb-src\nURIs: http://127.0.0.1:3142/debian/\n"
        "Suites: bookworm bookworm-updates\nComponents: main contrib\n"
        "Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg\n")
    assert mirror.find_mirror("bookworm", [str(deb822)]) == (
        "http://127.0.0.1:3142/debian", "/usr/share/keyrings/debian-archive-keyring.gpg")

    one_line = tmp_path / "sources.list"
    one_line.write_text("# deb http://commented.example/debian bookworm main\n"
                        "deb-src http://src.example/debian bookworm main\n"
                        "deb [arch=amd64 signed-by=/etc/k.gpg] http://mirror.example/debian bookworm main\n")
    assert mirror.find_mirror("bookworm", [str(one_line)]) == ("http://mirror.example/debian", "/etc/k.gpg")
    # No source of that suite: nothing found, and the script says so by its exit status.
    assert mirror.find_mirror("trixie", [str(one_line), str(deb822)]) is None
    assert mirror.main(["--suite", "trixie", str(one_line)]) == 1


def test_constraints_pin_every_dependency_exactly():
    lines = [l for l in (ROOT / "constraints.txt").read_text().splitlines() if l and not l.startswith("#")]
    pins = dict(l.split("==", 1) for l in lines)
    assert all("==" in l for l in lines), [l for l in lines if "==" not in l]
    for name in ("sapien", "numpy", "scipy", "open3d", "opencv-python-headless", "py_trees", "pluggy",
                 "hydra-core", "omegaconf", "setuptools"):
        assert name in pins, f"constraints.txt does not pin {name}"
    assert not any(n.lower() == "ppsframework" for n in pins)


def _sources(tmp_path: Path) -> Path:
    """A copy of what the wheel is built from, so no build/ or egg-info lands in the checkout."""
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    for name in ("conf", "ppsframework", "plugins", "actions"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    return src


@pytest.fixture(scope="session")
def wheel(tmp_path_factory) -> Path:
    """The project's wheel, built once a test process (session-wide: conftest runs the slow tests
    first, so this module's tests do not run side by side)."""
    return _build_wheel(tmp_path_factory.mktemp("wheel"))


def _build_wheel(tmp_path: Path) -> Path:
    out = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                          "-w", str(tmp_path / "dist"), str(_sources(tmp_path))],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    (wheel,) = (tmp_path / "dist").glob("ppsframework-*.whl")
    return wheel


def test_wheel_holds_every_module_and_config_file(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    inside = {"ppsframework": "ppsframework", "plugins": "ppsframework/plugins", "actions": "ppsframework/actions"}
    modules = {f"{inside[pkg]}/{p.relative_to(ROOT / pkg).as_posix()}" for pkg in inside
               for p in (ROOT / pkg).rglob("*.py") if "__pycache__" not in p.parts}
    configs = {"ppsframework/conf/" + p.relative_to(ROOT / "conf").as_posix()
               for p in (ROOT / "conf").rglob("*.yaml")}
    configs |= {"ppsframework/actions/skills/" + p.name for p in (ROOT / "actions" / "skills").glob("*.xml")}
    assert "ppsframework/conf/config.yaml" in configs and "ppsframework/actions/skills/grasp.xml" in configs
    assert len(modules) > 30
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert tops == {"ppsframework"}, f"the wheel installs more than one import package: {sorted(tops)}"
    assert not modules - names, f"modules missing from the wheel: {sorted(modules - names)}"
    assert not configs - names, f"config and skill files missing from the wheel: {sorted(configs - names)}"
    entry_points = next(n for n in names if n.endswith(".dist-info/entry_points.txt"))
    assert "baxter = ppsframework.plugins.bodies.baxter" in zipfile.ZipFile(wheel).read(entry_points).decode()


@pytest.mark.slow
@pytest.mark.parametrize("cv2_build", ["headless", "gui"])
def test_wheel_install_runs_from_another_directory(tmp_path, wheel, cv2_build):
    """``pip install`` of the wheel (not editable) into a fresh venv; ``pps-run`` from elsewhere
    (check-fresh runs the whole tiny curriculum so, in a venv of its own).

    The fresh venv gets the dependencies from this venv's site-packages through a path file
    (nothing is downloaded); ppsframework itself comes only from the wheel: this venv's editable
    install is not on the new venv's path (its finder is a .pth that only a site directory runs).

    A plain ``pip install ppsframework`` brings both OpenCV builds: ``opencv-python`` (SAPIEN
    requires it) and ``opencv-python-headless`` (this project's), which share the ``cv2``
    package; pip installs the headless one first and the GUI one over it, so the GUI build's
    ``cv2`` is the one imported.  ``gui`` puts that build in front (as that install leaves it);
    ``headless`` is the set-up's own.  Either way ``cv2`` loads and the perception sees the palm.
    """
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    (site / "zz_project_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    out = subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    if cv2_build == "gui":  # the pinned GUI build, in front of this venv's headless one
        pin = next(line for line in (ROOT / "constraints.txt").read_text().splitlines()
                   if line.startswith("opencv-python=="))
        out = subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", pin],
                             capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, out.stderr

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    where = subprocess.run([str(py), "-c", "import ppsframework, ppsframework.config as c; "
                            "print(ppsframework.__file__); print(c.conf_dir())"],
                           cwd=elsewhere, env=env, capture_output=True, text=True, check=True).stdout.split()
    assert all(Path(p).is_relative_to(site) for p in where), where
    assert where[1].endswith("ppsframework/conf")
    cv2_at = subprocess.run([str(py), "-c", "import cv2; print(cv2.__file__)"], cwd=elsewhere, env=env,
                            capture_output=True, text=True, check=True).stdout.strip()
    assert Path(cv2_at).is_relative_to(site) == (cv2_build == "gui"), cv2_at

    run_dir = elsewhere / "run"  # a short run: the configs, the plugins and the world all load from the wheel
    out = subprocess.run([str(venv / "bin" / "pps-run"), "curriculum=babble", "curriculum.stages.babble.params.nodes=30",
                          f"hydra.run.dir={run_dir}"],
                         cwd=elsewhere, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert (run_dir / "report.md").stat().st_size > 0
    import json

    started = json.loads((run_dir / "run.json").read_text())
    assert list(started["config"]["curriculum"]["stages"]) == ["babble"]
    babble = json.loads((run_dir / "summary.json").read_text())["stages"]["babble"]
    assert babble["nodes_without_view"] < babble["nodes"], "the perception saw the palm"
    assert started["versions"]["sapien"] == "3.0.3" and started["versions"]["ppsframework"] == "0.1.0"

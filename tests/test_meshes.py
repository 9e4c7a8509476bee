"""The decimated-mesh cache: an entry stands on its own, whatever happens to the files it was
built from."""
import shutil

import pytest

CUBE = """v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1
f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8
"""

URDF = """<robot name="box">
  <link name="base">
    <visual><geometry><mesh filename="package://boxes/meshes/look.obj"/></geometry></visual>
    <collision><geometry><mesh filename="package://boxes/meshes/touch.obj"/></geometry></collision>
  </link>
</robot>
"""


@pytest.fixture
def source(tmp_path, monkeypatch):
    """A one-link URDF in a package ``boxes`` (as a virtualenv would hold it), and a cache of its own."""
    root = tmp_path / "env" / "share" / "boxes"
    (root / "meshes").mkdir(parents=True)
    (root / "meshes" / "look.obj").write_text(CUBE)
    (root / "meshes" / "touch.obj").write_text(CUBE.replace("v 1 1 1", "v 1 1 2"))
    (root / "box.urdf").write_text(URDF)
    monkeypatch.setenv("PPS_CACHE_DIR", str(tmp_path / "cache"))
    return root


def test_a_cached_urdf_keeps_its_collision_meshes_when_the_source_is_removed(source, tmp_path):
    from ppsframework.plugins.bodies.meshes import _MESH_RE, decimated_urdf, missing_meshes

    touch = (source / "meshes" / "touch.obj").read_bytes()
    out = decimated_urdf(source / "box.urdf", 0.5)
    names = _MESH_RE.findall(out.read_text())
    assert len(names) == 2 and all(str(tmp_path / "cache") in n for n in names)
    shutil.rmtree(tmp_path / "env")  # the environment it was built from is gone
    assert missing_meshes(out) == []
    collision = [n for n in names if "touch" in n]
    assert len(collision) == 1 and open(collision[0], "rb").read() == touch


def test_a_cache_entry_missing_a_file_is_built_again(source):
    from pathlib import Path

    from ppsframework.plugins.bodies.meshes import _MESH_RE, decimated_urdf, missing_meshes

    out = decimated_urdf(source / "box.urdf", 0.5)
    gone = next(n for n in _MESH_RE.findall(out.read_text()) if "touch" in n)
    Path(gone).unlink()
    assert missing_meshes(out) == [gone]
    again = decimated_urdf(source / "box.urdf", 0.5)
    assert again == out and missing_meshes(again) == []


def test_a_bad_decimation_ratio_is_refused(source):
    from ppsframework.plugins.bodies.meshes import decimated_urdf

    with pytest.raises(ValueError, match="ratio"):
        decimated_urdf(source / "box.urdf", 0)


def test_an_entry_another_process_finished_meanwhile_is_kept(source, monkeypatch):
    """A process that finds no usable entry builds one; if another process's whole entry has
    appeared by the time it is done, that entry stays (processes may be loading from it)."""
    import ppsframework.plugins.bodies.meshes as meshes

    out = meshes.decimated_urdf(source / "box.urdf", 0.5)
    before = out.parent.stat().st_ino
    real, calls = meshes.missing_meshes, []

    def stale_at_first(urdf):  # the first look finds it unusable, as if not yet written
        calls.append(urdf)
        return ["not yet"] if len(calls) == 1 else real(urdf)

    monkeypatch.setattr(meshes, "missing_meshes", stale_at_first)
    assert meshes.decimated_urdf(source / "box.urdf", 0.5) == out
    assert len(calls) == 2 and out.parent.stat().st_ino == before and real(out) == []
    assert not [p for p in out.parent.parent.iterdir() if p.name.startswith(".build-")]

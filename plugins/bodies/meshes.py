"""Decimated visual meshes for a URDF, cached outside the repository.

The original Baxter meshes (~412k triangles) make a 160x120 colour frame cost ~45-100 ms on
Mesa's lavapipe.  Quadric decimation of every visual mesh to a fraction of its triangles looks the
same at that resolution and renders several times faster.  The decimated meshes and a rewritten
URDF that points at them are written once into a cache directory keyed by a hash of the source
URDF, the source mesh files and the decimation ratio, and rebuilt when missing.  The entry is
self-contained: the collision meshes are copied into it unchanged, so that removing the
environment the entry was built from (a virtualenv, a worktree) cannot leave it pointing at files
that are gone, which would silently drop those links' collision shapes.
"""
from __future__ import annotations

import hashlib
import os
import re
import shutil
import tempfile
from pathlib import Path

import numpy as np

CACHE_VERSION = 2  # 2: collision meshes copied into the entry


def cache_root() -> Path:
    """``$PPS_CACHE_DIR`` or ``$XDG_CACHE_HOME/ppsframework`` (default ``~/.cache/ppsframework``)."""
    env = os.environ.get("PPS_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME", str(Path.home() / ".cache"))
    return Path(xdg) / "ppsframework"


_MESH_RE = re.compile(r'<mesh\s+filename="([^"]+)"')
_VISUAL_RE = re.compile(r"<visual>.*?</visual>", re.S)


def resolve_package_uri(uri: str, urdf_path: Path) -> Path:
    """Map ``package://<pkg>/<rest>`` to a file, searching upwards from the URDF's directory.

    >>> # package://example-robot-data/robots/baxter_description/meshes/x.DAE
    >>> # resolves to <share>/example-robot-data/robots/baxter_description/meshes/x.DAE
    """
    if not uri.startswith("package://"):
        p = Path(uri)
        return p if p.is_absolute() else (urdf_path.parent / p).resolve()
    rest = uri[len("package://"):]
    pkg, _, sub = rest.partition("/")
    for parent in urdf_path.resolve().parents:
        if parent.name == pkg and (parent / sub).exists():
            return parent / sub
        if (parent / pkg / sub).exists():
            return parent / pkg / sub
    raise FileNotFoundError(f"cannot resolve {uri!r} from {urdf_path}")


def _hash_files(paths: list[Path], extra: str) -> str:
    h = hashlib.sha256(extra.encode())
    for p in sorted(set(paths)):
        h.update(str(p.name).encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def _load_parts(mesh_file: Path):
    """Read a mesh with SAPIEN's own importer: a list of (vertices, triangles, rgba) parts."""
    import sapien

    shape = sapien.render.RenderShapeTriangleMesh(str(mesh_file))
    parts = []
    for part in shape.parts:
        parts.append((np.asarray(part.vertices, dtype=np.float64),
                      np.asarray(part.triangles, dtype=np.int32),
                      list(part.material.base_color)))
    return parts


def _decimate(vertices: np.ndarray, triangles: np.ndarray, ratio: float):
    import open3d as o3d

    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(vertices),
                                     o3d.utility.Vector3iVector(triangles))
    mesh.remove_duplicated_vertices()
    target = max(4, int(len(triangles) * ratio))
    if len(triangles) > 64:
        mesh = mesh.simplify_quadric_decimation(target_number_of_triangles=target)
    mesh.remove_unreferenced_vertices()
    return np.asarray(mesh.vertices), np.asarray(mesh.triangles)


def _write_obj(path: Path, parts) -> int:
    """Write parts as one OBJ with a material per part; return the triangle count."""
    mtl = path.with_suffix(".mtl")
    lines = [f"mtllib {mtl.name}"]
    mlines = []
    offset = 1
    n_tri = 0
    for k, (v, t, rgba) in enumerate(parts):
        mlines += [f"newmtl m{k}", "Kd {:.4f} {:.4f} {:.4f}".format(*rgba[:3]), f"d {rgba[3]:.4f}", ""]
        lines.append(f"o part{k}")
        lines.append(f"usemtl m{k}")
        lines += ["v {:.6f} {:.6f} {:.6f}".format(*x) for x in v]
        lines += ["f {} {} {}".format(*(tri + offset)) for tri in t]
        offset += len(v)
        n_tri += len(t)
    mtl.write_text("\n".join(mlines))
    path.write_text("\n".join(lines) + "\n")
    return n_tri


def decimated_urdf(urdf_path: str | Path, ratio: float = 0.1) -> Path:
    """Return the path of a cached URDF whose visual meshes are decimated to ``ratio``.

    Collision meshes are byte-for-byte copies of their original files.  The cache entry is built
    atomically (written in a temporary directory, then renamed), and built again if a file it
    names is missing.
    """
    if not 0 < ratio <= 1:
        raise ValueError(f"mesh decimation ratio must be in (0, 1], got {ratio!r}")
    urdf_path = Path(urdf_path).resolve()
    text = urdf_path.read_text()
    uris = sorted(set(_MESH_RE.findall(text)))
    files = {u: resolve_package_uri(u, urdf_path) for u in uris}
    key = _hash_files([urdf_path, *files.values()], f"v{CACHE_VERSION}:{ratio}")
    out_dir = cache_root() / "meshes" / f"{urdf_path.stem}-{key}"
    out_urdf = out_dir / urdf_path.name
    if _usable(out_urdf):
        return out_urdf

    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".build-", dir=out_dir.parent))
    visual_uris = {u for block in _VISUAL_RE.findall(text) for u in _MESH_RE.findall(block)}
    decimated: dict[str, Path] = {}
    for k, uri in enumerate(sorted(visual_uris)):
        src = files[uri]
        parts = [(*_decimate(v, t, ratio), rgba) for v, t, rgba in _load_parts(src)]
        dst = tmp / f"{k:03d}_{src.stem}.obj"
        _write_obj(dst, parts)
        decimated[uri] = out_dir / dst.name

    def rewrite_visual(match: re.Match) -> str:
        return _MESH_RE.sub(lambda m: f'<mesh filename="{decimated[m.group(1)]}"', match.group(0))

    new_text = _VISUAL_RE.sub(rewrite_visual, text)
    copied: dict[str, Path] = {}
    for k, uri in enumerate(sorted(set(_MESH_RE.findall(_VISUAL_RE.sub("", text))))):
        name = f"collision_{k:03d}_{files[uri].name}"
        shutil.copyfile(files[uri], tmp / name)
        copied[uri] = out_dir / name
    new_text = _MESH_RE.sub(lambda m: f'<mesh filename="{copied[m.group(1)]}"'
                            if m.group(1) in copied else m.group(0), new_text)
    (tmp / urdf_path.name).write_text(new_text)
    if _usable(out_urdf):  # another process built it meanwhile
        shutil.rmtree(tmp, ignore_errors=True)
        return out_urdf
    if out_dir.exists():  # a stale entry (a file it names is gone), and only that: replace it
        shutil.rmtree(out_dir, ignore_errors=True)
    try:
        os.replace(tmp, out_dir)
    except OSError:  # another process won the race; use its copy
        shutil.rmtree(tmp, ignore_errors=True)
    return out_urdf


def _usable(urdf: Path) -> bool:
    """A cache entry's URDF exists and every mesh file it names is there."""
    return urdf.exists() and not missing_meshes(urdf)


def missing_meshes(urdf: Path) -> list[str]:
    """The mesh files ``urdf`` names (absolute paths) that do not exist."""
    return [f for f in _MESH_RE.findall(urdf.read_text()) if not Path(f).exists()]

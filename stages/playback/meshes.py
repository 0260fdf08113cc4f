"""A robot's visual meshes as Rerun can show them: OBJ, STL and glTF as they are; COLLADA (Baxter's ``.DAE``)
converted once to binary glTF with trimesh (+ pycollada), the well-kept library for mesh formats (quadric
decimation was tried to shrink Baxter's 18 MB of meshes: it tore the torso's shading; the recording logs the
links that never move once, for every scenario), and cached in
``$XDG_CACHE_HOME/lfd-pipeline/meshes`` keyed by the file's content hash (written atomically: a killed
conversion leaves no half file). Used by the recording only."""

from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from pathlib import Path

#: trimesh reads COLLADA through pycollada without our importing it: named so that cache keys carry its version.
__distributions__ = ("pycollada",)

MEDIA = {".obj": "model/obj", ".stl": "model/stl", ".glb": "model/gltf-binary", ".gltf": "model/gltf+json"}


def cache_dir() -> Path:
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "lfd-pipeline" / "meshes"


@lru_cache(maxsize=None)
def asset(path: str) -> tuple[bytes, str]:
    """(contents, media type) of the mesh file ``path`` for ``rr.Asset3D``."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext in MEDIA:
        return p.read_bytes(), MEDIA[ext]
    if ext != ".dae":
        raise ValueError(f"{p}: mesh format {ext} is not one Rerun or this converter reads")
    raw = p.read_bytes()
    out = cache_dir() / f"{hashlib.sha256(raw).hexdigest()[:32]}.glb"
    if not out.is_file():
        import trimesh

        scene = trimesh.load(p, force="scene")
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
        try:
            tmp.write_bytes(scene.export(file_type="glb"))
            os.replace(tmp, out)
        finally:
            tmp.unlink(missing_ok=True)
    return out.read_bytes(), MEDIA[".glb"]

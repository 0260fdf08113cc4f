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

#: trimesh reads COLLADA through pycollada and decimates through fast-simplification without our importing
#: them: named so that cache keys carry their versions.
__distributions__ = ("pycollada", "fast-simplification")

MEDIA = {".obj": "model/obj", ".stl": "model/stl", ".glb": "model/gltf-binary", ".gltf": "model/gltf+json"}


def cache_dir() -> Path:
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "lfd-pipeline" / "meshes"


def _keep_look(original, simplified):
    """The decimated mesh with the original's material or colour (decimation drops them: the part turns grey)."""
    import trimesh

    vis = original.visual
    if getattr(vis, "kind", None) == "texture" and getattr(vis, "uv", None) is None:
        simplified.visual = trimesh.visual.TextureVisuals(material=vis.material)
    elif getattr(vis, "kind", None) in ("face", "vertex"):
        simplified.visual = trimesh.visual.ColorVisuals(simplified, face_colors=vis.main_color)
    return simplified


@lru_cache(maxsize=None)
def asset(path: str, keep: float = 1.0) -> tuple[bytes, str]:
    """(contents, media type) of the mesh file ``path`` for ``rr.Asset3D``; ``keep`` < 1 keeps that fraction
    of the faces of every part of more than 2000 (quadric decimation, trimesh + fast-simplification: for a
    robot drawn once per demo, where the full meshes would make the file ten times bigger)."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext in MEDIA and keep >= 1.0:
        return p.read_bytes(), MEDIA[ext]
    if ext != ".dae" and ext not in MEDIA:
        raise ValueError(f"{p}: mesh format {ext} is not one Rerun or this converter reads")
    raw = p.read_bytes()
    tag = "" if keep >= 1.0 else f"-keep{keep:.3f}"
    out = cache_dir() / f"{hashlib.sha256(raw).hexdigest()[:32]}{tag}.glb"
    if not out.is_file():
        import trimesh

        scene = trimesh.load(p, force="scene")
        if keep < 1.0:
            for name, g in list(scene.geometry.items()):
                if len(g.faces) > 2000:
                    scene.geometry[name] = _keep_look(g, g.simplify_quadric_decimation(percent=1.0 - keep))
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
        try:
            tmp.write_bytes(scene.export(file_type="glb"))
            os.replace(tmp, out)
        finally:
            tmp.unlink(missing_ok=True)
    return out.read_bytes(), MEDIA[".glb"]

"""Artifacts: what stages pass to each other, and how the runner stores them.

An artifact type implements ``to_store() -> (arrays, meta)`` (a mapping of name to ``np.ndarray`` and a
JSON-able dict) and ``from_store(arrays, meta)``. The runner writes ``<name>.npz`` (never pickle) and
``<name>.json`` and hashes the content (dtype, shape and bytes of every array plus canonical metadata).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from pipeline.hashing import hash_arrays


@runtime_checkable
class Artifact(Protocol):
    def to_store(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]: ...

    @classmethod
    def from_store(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> "Artifact": ...


def content_hash(artifact: Artifact) -> str:
    arrays, meta = artifact.to_store()
    return hash_arrays(arrays, {"type": type(artifact).__qualname__, "meta": meta})


def save_artifact(artifact: Artifact, folder: Path, name: str) -> list[Path]:
    """Write ``name.npz`` and ``name.json`` into ``folder``; return the paths written."""
    arrays, meta = artifact.to_store()
    npz, js = folder / f"{name}.npz", folder / f"{name}.json"
    with open(npz, "wb") as f:
        np.savez(f, **{k: np.ascontiguousarray(v) for k, v in arrays.items()})
    js.write_text(json.dumps(meta, indent=1, sort_keys=True, allow_nan=False))
    return [npz, js]


def load_artifact(cls: type, folder: Path, name: str) -> Artifact:
    with np.load(folder / f"{name}.npz", allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads((folder / f"{name}.json").read_text())
    return cls.from_store(arrays, meta)

"""The raw files of a dataset, read by the runner so that stages never open a path."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field


@dataclass(frozen=True)
class SourceFile:
    """One raw input file: ``name`` is its path relative to the dataset folder (hashed), ``display`` the
    path shown in messages (not hashed), ``data`` its bytes."""

    name: str
    display: str
    data: bytes = field(repr=False)


@dataclass(frozen=True)
class SourceFiles:
    """Every raw file a dataset names, in the order its globs give them."""

    files: tuple[SourceFile, ...]

    def to_store(self):
        # Raw files are never stored again by the runner: only their identity goes into keys.
        return {}, {"files": [[f.name, hashlib.sha256(f.data).hexdigest()] for f in self.files]}

    @classmethod
    def from_store(cls, arrays, meta):  # pragma: no cover - never cached
        raise TypeError("SourceFiles are read from the dataset folder, not from the cache")

"""Reproducibility as a product feature: ``lfd lock`` writes ``lfd.lock`` beside ``dataset.toml`` (each stage's
cache key, the content hash of each output and of each recording by content), ``lfd verify`` recomputes every
stage from nothing in a temporary folder and reports each stage whose outputs differ: the stage, the output, the
array and its first differing index (against the locked outputs, when OUT still holds them).

What makes the floats reproducible here: the lock file pins every library; numba compiles without fastmath;
every random draw has a seed from ``dataset.toml``; the stages' threads split work into independent pieces
(demos, K values) whose results do not depend on the thread count; the recordings are cut into chunks by size
only. The lock also records the machine's numpy SIMD features: bit-equality across machines with other
features (numpy's exp and log have CPU-specific kernels) is not promised, and ``verify`` says when they differ.
Knows the runner, nothing of the stages."""

from __future__ import annotations

import json
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from pipeline.recording import content_hash as recording_hash

LOCK = "lfd.lock"
FORMAT = 1


def environment() -> dict:
    """What the bits depend on beyond the code and the data: the CPU's SIMD features numpy dispatches on."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as feats
    except ImportError:  # pragma: no cover - older numpy
        from numpy.core._multiarray_umath import __cpu_features__ as feats
    return {"machine": platform.machine(), "numpy": np.__version__,
            "simd": sorted(k for k, v in feats.items() if v)}


def entries(runner, states) -> dict:
    """stage -> {key, outputs: {name: content hash}, recordings: {file: content hash}} of a finished run."""
    out = {}
    for st in states:
        m = st.manifest or {}
        folder = runner.out_dir / st.spec.name
        out[st.spec.name] = {
            "key": st.key,
            "outputs": {k: v["content_hash"] for k, v in sorted((m.get("outputs") or {}).items())},
            "recordings": {p.name: recording_hash(p) for p in sorted(folder.glob("*.rrd"))},
        }
    return out


def write(dataset_folder: Path, stages: dict) -> Path:
    path = Path(dataset_folder) / LOCK
    doc = {"format": FORMAT, "environment": environment(), "stages": stages}
    tmp = path.with_name(f".{LOCK}.tmp-{os.getpid()}")
    tmp.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, path)
    return path


def read(dataset_folder: Path) -> dict:
    from contract.errors import ConfigError

    path = Path(dataset_folder) / LOCK
    if not path.is_file():
        raise ConfigError(f"{path}: no lock file; write one with `lfd lock {dataset_folder}`")
    try:
        doc = json.loads(path.read_text())
    except ValueError as e:
        raise ConfigError(f"{path}: not a lock file ({e})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or not isinstance(doc.get("stages"), dict):
        raise ConfigError(f"{path}: not a lock file of format {FORMAT}; write it again with `lfd lock`")
    return doc


def _first_difference(a_npz: Path, b_npz: Path) -> str:
    """'array X, index (i, j): a vs b' for the first element that differs between two saved artifacts."""
    with np.load(a_npz, allow_pickle=False) as za, np.load(b_npz, allow_pickle=False) as zb:
        for name in sorted(set(za.files) | set(zb.files)):
            if name not in za.files or name not in zb.files:
                return f"array {name} only in {'the locked' if name in za.files else 'the recomputed'} outputs"
            x, y = za[name], zb[name]
            if x.shape != y.shape or x.dtype != y.dtype:
                return f"array {name}: shape/dtype {x.shape} {x.dtype} locked, {y.shape} {y.dtype} now"
            diff = (x != y) & ~((x != x) & (y != y)) if x.dtype.kind in "fc" else x != y
            if diff.any():
                idx = tuple(int(i) for i in np.argwhere(diff)[0])
                return f"array {name}, first at index {idx}: {x[idx]!r} locked, {y[idx]!r} now"
    return "the arrays are equal; the metadata differs"


def verify(pipeline, dataset_folder: Path, locked_out: Path | None = None, console=None) -> tuple[list[str], float]:
    """Recompute ``dataset_folder`` from nothing and compare with its lock: (one line per difference, seconds).
    ``locked_out``: an output root whose entries still match the lock, for array-level differences."""
    from pipeline.runner import Runner

    doc = read(dataset_folder)
    t0 = time.perf_counter()
    tmp = Path(tempfile.mkdtemp(prefix="lfd-verify-"))
    try:
        r = Runner(pipeline, dataset_folder, tmp, console=console)
        states = r.run()
        now = entries(r, states)
        problems = []
        env, env_now = doc.get("environment") or {}, environment()
        for stage, want in doc["stages"].items():
            got = now.get(stage)
            if got is None:
                problems.append(f"{stage}: in the lock, not in this pipeline")
                continue
            if got["key"] != want.get("key"):
                problems.append(f"{stage}: cache key differs (code, parameters, data or libraries changed since "
                                f"the lock was written): {want.get('key', '')[:12]} locked, {got['key'][:12]} now")
            for name, h in (want.get("outputs") or {}).items():
                if got["outputs"].get(name) == h:
                    continue
                where = ""
                old = (locked_out / r.ds.name / stage) if locked_out else None
                if old is not None and (old / f"{name}.npz").is_file() and \
                        json.loads((old / "manifest.json").read_text()).get("outputs", {}).get(name, {}) \
                        .get("content_hash") == h:
                    where = ": " + _first_difference(old / f"{name}.npz", r.out_dir / stage / f"{name}.npz")
                problems.append(f"{stage}: output {name} ({name}.npz) differs{where}")
            for file, h in (want.get("recordings") or {}).items():
                if got["recordings"].get(file) != h:
                    problems.append(f"{stage}: recording {file} differs in content")
        for stage in now:
            if stage not in doc["stages"]:
                problems.append(f"{stage}: not in the lock (write it again with `lfd lock`)")
        if problems and env.get("simd") != env_now.get("simd"):
            problems.append(f"note: the lock was written on a machine with numpy SIMD features {env.get('simd')}, "
                            f"this one has {env_now.get('simd')}: bit-equality is not promised across them")
        return problems, time.perf_counter() - t0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

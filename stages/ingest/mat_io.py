"""MATLAB ``.mat`` files (MAT 5, what ``save`` writes by default up to ``-v7``), read with ``scipy.io.loadmat``.

Most learning-from-demonstration datasets of the last decade ship as ``.mat``: one variable holds the demos
as a cell array (``smoothData{k}``, each samples x channels) or a struct array (``demos(k).pos`` beside
``demos(k).time``). ``source.demos`` is the path to each demo's samples: names joined by ``.``, and one
``{}`` where the path runs over the elements of a cell or struct array (``smoothData{}``, ``demos{}.pos``).
``source.time`` is the path to each demo's time (same shape of path), or ``source.rate_hz`` gives the
sample rate when the file holds no time. Each array is samples x channels or channels x samples:
``source.layout`` says which, or ``auto`` infers it (the dimension that matches the time vector, else the
only dimension of at most 12) and asks when it cannot tell.

MAT 7.3 files are HDF5 containers, which ``loadmat`` cannot read: they are refused with what to do.
"""

from __future__ import annotations

import io
from typing import Any, Sequence

import numpy as np

from contract.errors import InputError
from stages.ingest.tables import RawDemo
from stages.units import UNIT_TO_SI

HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
MAX_CHANNELS = 12  # "auto" layout: a dimension this small is the channels


def _keys(node: Any) -> list[str]:
    return sorted(k for k in node if not k.startswith("__")) if isinstance(node, dict) else []


def _items(node: Any) -> list:
    """The elements a ``{}`` runs over: a cell array (list or object ndarray), or one struct (a dict)."""
    if isinstance(node, dict):
        return [node]
    if isinstance(node, np.ndarray) and node.dtype == object:
        return list(node.ravel())
    if isinstance(node, (list, tuple)):
        return list(node)
    if isinstance(node, np.ndarray):  # a numeric array where a cell was expected: one demo
        return [node]
    return [node]


def resolve(root: dict, path: str, display: str, key: str) -> list[tuple[str, Any]]:
    """The values at ``path`` (one per element where the path says ``{}``), each with its concrete path
    (``demos{3}.pos``) for messages."""
    parts = path.split(".")
    if sum(p.count("{}") for p in parts) > 1:
        raise InputError(f"{display}: dataset key source.{key} = {path!r}: at most one '{{}}' (the demos)")
    found = [("", root)]
    for part in parts:
        name, many = (part[:-2], True) if part.endswith("{}") else (part, False)
        nxt = []
        for where, node in found:
            if not isinstance(node, dict) or name not in node:
                here = where or "the file"
                raise InputError(f"{display}: dataset key source.{key} = {path!r}: no '{name}' in {here}; "
                                 f"there: {_keys(node) or type(node).__name__}")
            value = node[name]
            label = f"{where}.{name}" if where else name
            if many:
                nxt += [(f"{label}{{{k + 1}}}", v) for k, v in enumerate(_items(value))]
            else:
                nxt.append((label, value))
        found = nxt
    return found


def _samples(arr: Any, where: str, display: str, layout: str, n_time: int | None) -> np.ndarray:
    """A demo's samples as (n_samples, n_channels) float64."""
    a = np.asarray(arr)
    if a.dtype == object or a.ndim not in (1, 2) or not np.issubdtype(a.dtype, np.number):
        raise InputError(f"{display}: {where}: expected a numeric matrix, found "
                         f"{a.dtype} of shape {a.shape}")
    a = a.astype(np.float64).reshape(len(a), -1) if a.ndim == 1 else a.astype(np.float64)
    rows, cols = a.shape
    if layout == "channels_x_samples":
        return np.ascontiguousarray(a.T)
    if layout == "samples_x_channels":
        return a
    if n_time is not None and rows != cols and n_time in (rows, cols):
        return a if rows == n_time else np.ascontiguousarray(a.T)
    if (rows <= MAX_CHANNELS) != (cols <= MAX_CHANNELS):
        return a if cols <= MAX_CHANNELS else np.ascontiguousarray(a.T)
    raise InputError(f"{display}: {where}: a {rows} x {cols} matrix; cannot tell samples from channels: set "
                     f"source.layout = \"samples_x_channels\" or \"channels_x_samples\"")


def _load_child(data: bytes, conn) -> None:
    from scipy.io import loadmat
    from scipy.io.matlab import MatReadError

    try:
        conn.send(("ok", loadmat(io.BytesIO(data), simplify_cells=True)))
    except (MatReadError, ValueError, TypeError, OSError, EOFError, IndexError, KeyError, OverflowError,
            MemoryError, UnicodeDecodeError, AttributeError, NotImplementedError) as e:
        conn.send(("error", f"{type(e).__name__}: {e}"))
    finally:
        conn.close()


def _load_isolated(data: bytes, display: str) -> dict:
    """scipy's ``loadmat`` in a forked child: on a corrupt file its C parser can crash the process (found by
    tests/test_fuzz_readers.py: a segmentation fault), which must be a message about the file instead."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    child = ctx.Process(target=_load_child, args=(data, send), daemon=True)
    child.start()
    send.close()
    try:
        status, payload = recv.recv()
    except EOFError:
        status, payload = "crash", None
    finally:
        recv.close()
        child.join()
    if status == "ok":
        return payload
    if status == "error":
        raise InputError(f"{display}: not a readable MAT 5 file ({payload})")
    raise InputError(f"{display}: not a readable MAT 5 file (the MAT parser crashed on it: exit {child.exitcode})")


def read_mat(display: str, name: str, data: bytes, source, channels: Sequence[str], space: str) -> list[RawDemo]:
    """Every demo of one ``.mat`` file (named ``<file stem>_<k>``, k from 1 as MATLAB counts)."""
    from stages.ingest.readers import _select

    if data[:8] == HDF5_MAGIC or data[512:520] == HDF5_MAGIC:
        raise InputError(f"{display}: a MAT 7.3 file (HDF5), which this reader does not read; save it as MAT 5 "
                         f"in MATLAB (save(..., '-v7')) or Octave (save -mat7-binary)")
    root = _load_isolated(data, display)
    demos = resolve(root, source.demos, display, "demos")
    times = resolve(root, source.time, display, "time") if source.time else None
    if times is not None and len(times) != len(demos):
        raise InputError(f"{display}: source.demos gives {len(demos)} demo(s) and source.time {len(times)}")
    si, factor = UNIT_TO_SI[source.unit]
    out = []
    for k, (where, arr) in enumerate(demos):
        t = None
        if times is not None:
            t_where, t_arr = times[k]
            t = np.asarray(t_arr, dtype=np.float64).ravel() if np.asarray(t_arr).dtype != object else None
            if t is None:
                raise InputError(f"{display}: {t_where}: expected a numeric vector of times")
        x = _samples(arr, where, display, source.layout, None if t is None else len(t))
        if t is None:
            t = np.arange(len(x)) / source.rate_hz
        elif len(t) != len(x):
            raise InputError(f"{display}: {times[k][0]} has {len(t)} times and {where} {len(x)} samples")
        names = source.columns or (tuple("xyz"[: x.shape[1]]) if x.shape[1] <= 3 else
                                   tuple(f"c{i}" for i in range(x.shape[1])))
        if len(names) != x.shape[1]:
            raise InputError(f"{display}: {where} has {x.shape[1]} channels; source.columns names {len(names)}")
        idx = _select(display, channels, names, f"{where} (source.columns names its channels)")
        out.append(RawDemo(name=f"{name}_{k + 1}", source=f"{display}:{where}", time=t, values=x[:, idx] * factor,
                           records=np.arange(1, len(t) + 1), channels=tuple(names[i] for i in idx),
                           units=(si,) * len(idx), kind=space,
                           record_label="sample"))
    if not out:
        raise InputError(f"{display}: source.demos = {source.demos!r} holds no demo")
    return out

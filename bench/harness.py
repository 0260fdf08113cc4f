"""The benchmark harness: cases registered with ``@case``, each yielding runs of ``ours`` and of peers,
timed (median / min / max of ``repeat`` calls after one warm-up call) and measured for peak extra
memory (resident set high-water mark over the call, reset before it), written as rows to bench.json.

Adding a case: a function decorated with ``@case(group)`` that yields ``Run`` objects (one per
implementation) for the sizes it covers; ``Run.fn`` is called with no arguments.
"""

from __future__ import annotations

import gc
import json
import statistics
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Iterator

CASES: list[tuple[str, Callable[["Options"], Iterator["Run"]]]] = []


def case(group: str):
    def register(fn):
        CASES.append((group, fn))
        return fn

    return register


@dataclass
class Options:
    repeat: int = 5
    quick: bool = False
    only: str | None = None


@dataclass
class Run:
    case: str
    impl: str
    fn: Callable[[], object]
    n: int = 0
    m: int = 0
    d: int = 0
    band: float | None = None
    repeat: int | None = None
    memory: bool = True
    extra: dict = field(default_factory=dict)


@dataclass
class Row:
    case: str
    impl: str
    n: int
    m: int
    d: int
    band: float | None
    median_s: float
    min_s: float
    max_s: float
    peak_extra_bytes: int | None
    repeats: int
    extra: dict


def _status(key: str) -> int | None:
    try:
        for line in open("/proc/self/status"):
            if line.startswith(key):
                return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def peak_extra_bytes(fn: Callable[[], object]) -> int | None:
    """Resident memory high-water mark during ``fn()`` minus the resident memory before it (Linux:
    writing 5 to /proc/self/clear_refs resets the mark). Counts what C, numba and numpy allocate alike."""
    gc.collect()
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        return None
    before = _status("VmRSS")
    result = fn()
    peak = _status("VmHWM")
    del result
    if before is None or peak is None:
        return None
    return max(peak - before, 0)


def measure(run: Run, opts: Options) -> Row:
    run.fn()  # warm-up: compilation, caches, page faults of the inputs
    times = []
    for _ in range(run.repeat or opts.repeat):
        gc.collect()
        t0 = time.perf_counter()
        run.fn()
        times.append(time.perf_counter() - t0)
    mem = peak_extra_bytes(run.fn) if run.memory else None
    return Row(case=run.case, impl=run.impl, n=run.n, m=run.m, d=run.d, band=run.band,
               median_s=statistics.median(times), min_s=min(times), max_s=max(times), peak_extra_bytes=mem,
               repeats=len(times), extra=run.extra)


def run_all(opts: Options, out: Path, echo=print) -> list[Row]:
    rows: list[Row] = []
    out.mkdir(parents=True, exist_ok=True)
    for group, fn in CASES:
        if opts.only and opts.only not in group and opts.only not in fn.__name__:
            continue
        for run in fn(opts):
            if opts.only and opts.only not in group and opts.only not in fn.__name__ and opts.only not in run.case:
                continue
            if run.fn is None:  # a row measured elsewhere (e.g. compile time in a subprocess)
                row = Row(run.case, run.impl, run.n, run.m, run.d, run.band, **run.extra.pop("timing"),
                          peak_extra_bytes=None, repeats=run.extra.pop("repeats", 1), extra=run.extra)
            else:
                row = measure(run, opts)
            rows.append(row)
            echo(_fmt_row(row))
            tmp = out / ".bench.json.tmp"
            tmp.write_text(json.dumps([asdict(r) for r in rows], indent=1))
            tmp.replace(out / "bench.json")
    return rows


def _mib(b):
    return "-" if b is None else f"{b / 2**20:.1f}"


def _fmt_row(r: Row) -> str:
    band = "-" if r.band is None else f"{r.band:g}"
    return (f"{r.case:<28} {r.impl:<34} n={r.n:<6} m={r.m:<6} d={r.d:<2} band={band:<5} "
            f"median {r.median_s:9.4f} s  [{r.min_s:.4f}, {r.max_s:.4f}]  mem {_mib(r.peak_extra_bytes):>8} MiB")


def table(rows: list[Row]) -> str:
    """Rows grouped by (case, n, m, d, band): ours first, then each peer with its time and memory ratio
    to ours (ratio > 1: ours is faster / smaller)."""
    groups: dict[tuple, list[Row]] = {}
    for r in rows:
        groups.setdefault((r.case, r.n, r.m, r.d, r.band), []).append(r)
    lines = [f"{'case':<28} {'n':>6} {'d':>2} {'band':>5}  {'impl':<36} {'median s':>10} {'MiB':>8} "
             f"{'x slower than ours':>18} {'x memory':>9}"]
    for key, rs in groups.items():
        ours = [r for r in rs if r.impl.startswith("ours")]
        ref = ours[0] if ours else None
        for r in rs:
            ratio = mem_ratio = ""
            if ref is not None and r is not ref and not r.impl.startswith("ours"):
                ratio = f"{r.median_s / ref.median_s:.2f}"
                if r.peak_extra_bytes is not None and ref.peak_extra_bytes:
                    mem_ratio = f"{r.peak_extra_bytes / ref.peak_extra_bytes:.2f}"
            band = "-" if r.band is None else f"{r.band:g}"
            lines.append(f"{key[0]:<28} {r.n:>6} {r.d:>2} {band:>5}  {r.impl:<36} {r.median_s:>10.4f} "
                         f"{_mib(r.peak_extra_bytes):>8} {ratio:>18} {mem_ratio:>9}")
    return "\n".join(lines)

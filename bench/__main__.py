"""python -m bench [--out DIR] [--repeat N] [--quick] [--only GROUP]"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from bench import (  # noqa: F401  (register their cases)
    dtw_cases,
    ingest_cases,
    joint_angles_cases,
    playback_cases,
    preview_cases,
    synthesis_cases,
)
from bench.harness import Options, run_all, table

# glibc's adaptive mmap threshold would let a freed large block be reused from the heap, so a second
# call shows no resident growth; a fixed threshold maps and unmaps every block >= 64 KiB, so the
# resident high-water mark measures what each call allocates (for our code and the peers alike).
MALLOC_ENV = {"MALLOC_MMAP_THRESHOLD_": "65536", "MALLOC_TRIM_THRESHOLD_": "0"}


def main() -> None:
    if any(os.environ.get(k) != v for k, v in MALLOC_ENV.items()):
        os.execve(sys.executable, [sys.executable, "-m", "bench", *sys.argv[1:]], {**os.environ, **MALLOC_ENV})
    ap = argparse.ArgumentParser(description="benchmarks against the peer libraries")
    ap.add_argument("--out", type=Path, default=Path("outputs/bench"))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="small sizes only (a smoke run)")
    ap.add_argument("--only", default=None, help="only cases whose group, case function or case name contains this")
    a = ap.parse_args()
    rows = run_all(Options(repeat=a.repeat, quick=a.quick, only=a.only), a.out)
    text = table(rows)
    (a.out / "bench.txt").write_text(text + "\n")
    print()
    print(text)
    print(f"\nrows: {a.out / 'bench.json'}")


if __name__ == "__main__":
    main()

"""The ``playback`` stage's time on the shipped datasets (no peer does this step): datasets/lasa_sine (four
scenarios, the issue's 3 s budget) and datasets/baxter_obstacle (ten, with the widening searches), each
recomputed with its recording, upstream stages cached; the split between IK, search and simulation from the
stage's own manifest."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

from bench.harness import Run, case

ROOT = Path(__file__).resolve().parents[1]


@case("playback")
def playback_cases(opts):
    from pipeline.runner import Runner
    from stages.graph import PIPELINE

    names = ("lasa_sine",) if opts.quick else ("lasa_sine", "baxter_obstacle")
    for name in names:
        out = Path(tempfile.mkdtemp(prefix="lfd-bench-"))
        r = Runner(PIPELINE, ROOT / "datasets" / name, out)
        r.run()  # upstream cached; each timed call recomputes playback and its recording
        split = []

        def once(r=r, split=split):
            r.run(only="playback", force=True)
            m = json.loads((r.out_dir / "playback" / "manifest.json").read_text())
            split.append(m["metrics"]["summary"])

        once()
        s = split[-1]
        yield Run(f"playback_{name}", f"ours ({s['scenarios']} scenarios, with recording)", once, n=s["scenarios"],
                  repeat=3 if name == "baxter_obstacle" else None, memory=False,
                  extra={"split_s_one_run": {k: s[k] for k in ("ik_s", "search_s", "simulation_s")},
                         "met": s["met"]})

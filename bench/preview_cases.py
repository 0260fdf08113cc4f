"""``lfd preview``'s time per recording (the real viewer rendering headless, under xvfb-run with Mesa's software
Vulkan here): the viewer's own start (a recording of one text note: joint_angles of lasa_sine, which passes its
input through) against every stage's recording of datasets/lasa_sine, so the part the viewer's start takes is
measured, not guessed. No peer renders recordings."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from bench.harness import Run, case

ROOT = Path(__file__).resolve().parents[1]


@case("preview")
def preview_cases(opts):
    if shutil.which("xvfb-run") is None:
        return
    from pipeline import viewer
    from pipeline.runner import Runner
    from stages.graph import PIPELINE

    out = Path(tempfile.mkdtemp(prefix="lfd-bench-"))
    r = Runner(PIPELINE, ROOT / "datasets" / "lasa_sine", out)
    r.run()
    stages = ("joint_angles", "dmp") if opts.quick else \
        ("joint_angles", "ingest", "dtw_align", "bic_select", "gmm_gmr", "dmp", "playback")
    for stage in stages:
        rrd = r.out_dir / stage / f"{stage}.rrd"
        png = out / f"{stage}.png"
        label = "viewer start (one text note)" if stage == "joint_angles" else f"{rrd.stat().st_size / 1e6:.1f} MB"
        yield Run(f"preview_lasa_sine_{stage}", f"lfd preview ({label})",
                  lambda rrd=rrd, png=png: viewer.screenshot(rrd, png), n=1, repeat=3, memory=False,
                  extra={"rrd_bytes": rrd.stat().st_size})

"""The recordings a user opens: valid, complete, reproducible in content, and rendered by the viewer."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, TEST_DATASETS, shared

from pipeline.recording import chunks, content_hash
from pipeline.runner import Runner
from stages.graph import PIPELINE

RERUN = str(Path(sys.executable).with_name("rerun"))


def run_ingest(folder, out):
    r = Runner(PIPELINE, folder, out)
    r.run()
    return r, r.out_dir / "ingest" / "ingest.rrd"


@pytest.fixture(scope="module")
def lasa(tmp_path_factory):
    return run_ingest(ROOT / "datasets" / "lasa_sine", tmp_path_factory.mktemp("lasa"))


def test_rrd_verifies(lasa):
    _, rrd = lasa
    p = subprocess.run([RERUN, "rrd", "verify", str(rrd)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr


def test_time_series_hold_the_demo_values(lasa):
    r, rrd = lasa
    demos = r.refs["demos"].get()
    per_entity = chunks(rrd)
    for d in demos.demos:
        for i, ch in enumerate(demos.channels):
            (rb,) = [b for b in per_entity[f"/plots/{d.name}/{ch}"] if "Scalars:scalars" in b.schema.names]
            got = np.array([v[0] for v in rb.column("Scalars:scalars").to_pylist()])
            np.testing.assert_array_equal(got, d.values[:, i])
            t = rb.column("time").cast("int64").to_numpy() * 1e-9
            np.testing.assert_allclose(t, d.time, atol=1e-9)
        assert f"/world/demos/{d.name}/path" in per_entity


def test_one_recording_id_per_run_and_a_blueprint(lasa):
    r, rrd = lasa
    from rerun.chunk import RrdReader

    reader = RrdReader(str(rrd))
    (entry,) = reader.recordings()
    assert entry.application_id == "lfd-pipeline" and entry.recording_id == r.recording_id
    m = json.loads((rrd.parent / "manifest.json").read_text())
    assert m["recording_id"] == r.recording_id
    assert len(reader.blueprints()) == 1


def test_content_is_reproducible_though_bytes_differ(lasa, tmp_path):
    _, rrd = lasa
    _, again = run_ingest(ROOT / "datasets" / "lasa_sine", tmp_path)
    assert rrd.read_bytes() != again.read_bytes()
    assert content_hash(rrd) == content_hash(again)


def test_skeleton_recording_has_bones_per_frame(tmp_path):
    shared("kinect_v2", "microsoft_labanotation")
    r, rrd = run_ingest(TEST_DATASETS / "kinect_labanotation", tmp_path)
    demos = r.refs["demos"].get()
    per_entity = chunks(rrd)
    for d in demos.demos:
        bones = per_entity[f"/world/demos/{d.name}/bones"]
        assert sum(rb.num_rows for rb in bones) == d.n_samples
        assert f"/plots/{d.name}/HandLeft.x" in per_entity


def test_viewer_renders_the_recording(lasa, tmp_path):
    """A headless screenshot of the viewer showing the ingest recording is not blank. ``--new``: without it a
    viewer already listening on port 9876 (a user's, or another test's) takes the file and no screenshot is
    taken."""
    if shutil.which("xvfb-run") is None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("xvfb-run missing under CI (.ci/run installs it)")
        pytest.skip("xvfb-run not installed (apt-get install xvfb mesa-vulkan-drivers)")
    _, rrd = lasa
    png = tmp_path / "shot.png"
    env = dict(os.environ, VK_ICD_FILENAMES="/usr/share/vulkan/icd.d/lvp_icd.x86_64.json")
    subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24", RERUN, str(rrd), "--new", "--bind", "127.0.0.1",
                    "--window-size", "1400x900", "--screenshot-to", str(png)], env=env, capture_output=True,
                   timeout=180)
    assert png.is_file() and png.stat().st_size > 50_000
    from PIL import Image

    img = np.asarray(Image.open(png).convert("L"), dtype=float)
    assert img.std() > 10  # plots and paths drawn, not a uniform window

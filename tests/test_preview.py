"""Every stage's recording of the two shipped experiments, looked at as a user would: rendered headless by the
real viewer through ``lfd preview`` while another viewer holds the default port, each checked for the views its
blueprint must hold (read back from the file) and for pixels (not a blank or single-colour window); units and
limits in the views' names; the web viewer served on 127.0.0.1."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT

from pipeline.recording import chunks
from pipeline.viewer import rerun_exe

STAGES = ("ingest", "joint_angles", "dtw_align", "bic_select", "gmm_gmr", "dmp", "playback")
LFD = str(Path(sys.executable).with_name("lfd"))


def _needs_screen():
    if shutil.which("xvfb-run") is None and not os.environ.get("DISPLAY"):
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("xvfb-run missing under CI (.ci/run installs it)")
        pytest.skip("xvfb-run not installed (apt-get install xvfb mesa-vulkan-drivers)")


def view_names(rrd: Path) -> list[str]:
    """The names of the views and containers of the recording's default blueprint."""
    names = []
    for entity, batches in chunks(rrd, kind="blueprint").items():
        for rb in batches:
            for col, vals in rb.to_pydict().items():
                if col.endswith("display_name"):
                    names += [v[0] if isinstance(v, list) else v for v in vals if v]
    return names


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    out = tmp_path_factory.mktemp("preview")
    for name in ("lasa_sine", "baxter_obstacle"):
        p = subprocess.run([LFD, "run", str(ROOT / "datasets" / name), "--out", str(out)], capture_output=True,
                           text=True, timeout=900)
        assert p.returncode == 0, p.stderr[-2000:]
    return out


@pytest.fixture
def default_port_taken():
    """A Rerun server on the default port 9876, as a user's open viewer would be (if the port is free)."""
    with socket.socket() as s:
        taken = s.connect_ex(("127.0.0.1", 9876)) == 0
    proc = None
    if not taken:
        proc = subprocess.Popen([rerun_exe(), "--serve-grpc", "--bind", "127.0.0.1", "--port", "9876"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for _ in range(100):
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", 9876)) == 0:
                    break
            time.sleep(0.1)
    yield
    if proc is not None:
        proc.terminate()
        proc.wait(timeout=10)


MUST_SHOW = {  # per stage, words some view or container name must hold (units, limits, what it shows)
    "ingest": ["channels as recorded ["],
    "dtw_align": ["accumulated cost", "aligned to the reference"],
    "bic_select": ["held-out log-likelihood", "GMR reproduction error ["],
    "gmm_gmr": ["GMR mean", "Gaussians in (time,"],
    "dmp": ["position [", "velocity [", "acceleration ["],
    "playback": ["verdict", "tracking error [mm]", "joint speed / rated"],
}


@pytest.mark.parametrize("dataset", ["lasa_sine", "baxter_obstacle"])
def test_every_stage_recording_renders_with_what_it_must_show(outputs, default_port_taken, dataset):
    _needs_screen()
    p = subprocess.run([LFD, "preview", str(ROOT / "datasets" / dataset), "--out", str(outputs)],
                       capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr[-2000:]
    from PIL import Image

    for stage in STAGES:
        rrd = outputs / dataset / stage / f"{stage}.rrd"
        png = rrd.with_name("preview.png")
        assert png.is_file(), f"{stage}: no preview ({p.stderr[-500:]})"
        names = view_names(rrd)
        for words in MUST_SHOW.get(stage, []):
            assert any(words in n for n in names), f"{dataset}/{stage}: no view named with {words!r}: {names}"
        img = np.asarray(Image.open(png).convert("L"), dtype=float)
        h, w = img.shape
        assert w >= 1400 and h >= 900
        if "joint_angles: not applied" in names:  # a Cartesian dataset: the stage passed its input through
            assert img.std() > 2  # the note's text
            continue
        assert img.std() > 10, f"{dataset}/{stage}: a uniform window"
        # Not one view drawn and the rest empty: most of the window below the top bar holds something.
        body = img[int(0.06 * h):int(0.95 * h)]
        tiles = [body[i:i + body.shape[0] // 6, j:j + w // 8] for i in range(0, body.shape[0] - 5, body.shape[0] // 6)
                 for j in range(0, w - 7, w // 8)]
        busy = np.mean([t.std() > 4 for t in tiles])
        assert busy > 0.3, f"{dataset}/{stage}: only {busy:.0%} of the window shows anything"
    if dataset == "baxter_obstacle":
        assert any("clearance [cm]" in n for n in view_names(outputs / dataset / "playback" / "playback.rrd"))
        names = view_names(outputs / dataset / "joint_angles" / "joint_angles.rrd")
        assert any("the person (left) and Baxter" in n for n in names)
        dmp = view_names(outputs / dataset / "dmp" / "dmp.rrd")
        assert any(n == "left_s1" for n in dmp)  # the joint that moves most is a tab (and the first one)


def test_joint_views_draw_limits_and_the_demos(outputs):
    rrd = outputs / "baxter_obstacle" / "dmp" / "dmp.rrd"
    entities = set(chunks(rrd))
    assert "/plots/position/left_s1/limits/upper" in entities and "/plots/velocity/left_s1/limits/lower" in entities
    assert any(e.startswith("/plots/position/left_s1/a_demos/") for e in entities)
    # faster_2x breaks s1's speed: its samples beyond the limit are marked
    assert any(e.endswith("faster_2x/beyond") and e.startswith("/plots/velocity/left_s1") for e in entities)
    ja = set(chunks(outputs / "baxter_obstacle" / "joint_angles" / "joint_angles.rrd"))
    assert any(e.startswith("/world/baxter_still/torso/visual_") for e in ja)  # Baxter with its meshes
    assert any(e.startswith("/world/demo_1/baxter/left_wrist/visual_") for e in ja)


def test_the_web_viewer_is_served_on_localhost(outputs):
    p = subprocess.Popen([LFD, "view", str(ROOT / "datasets" / "lasa_sine"), "--out", str(outputs), "--web",
                          "--stage", "dmp"], stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        line = p.stderr.readline()
        assert line.startswith("web viewer: http://127.0.0.1:"), line
        url = line.split()[2]
        with urllib.request.urlopen(url, timeout=20) as r:
            assert r.status == 200 and b"<html" in r.read(2000).lower()
    finally:
        p.terminate()  # lfd stops its viewer on SIGTERM
        p.wait(timeout=20)
        time.sleep(0.5)
        try:
            os.killpg(p.pid, 0)  # anything of the group still alive is a leak
            leaked = True
            os.killpg(p.pid, 9)
        except ProcessLookupError:
            leaked = False
        assert not leaked, "lfd view --web left its viewer running after SIGTERM"

"""The whole chain on a real recording: three hand-guided KUKA iiwa demos, ingest to dmp, as a user runs it."""

from __future__ import annotations

import json

import numpy as np
from conftest import TEST_DATASETS, shared


def test_kuka_shake_whole_chain(tmp_path, run_lfd):
    shared("kuka_iiwa14", "handguiding")
    out = tmp_path / "out"
    code, _, err = run_lfd("run", TEST_DATASETS / "kuka_shake", "--out", out)
    assert code == 0, err
    ds = out / "kuka_shake"
    stages = ["ingest", "joint_angles", "dtw_align", "bic_select", "gmm_gmr", "dmp", "playback"]
    for s in stages:
        m = json.loads((ds / s / "manifest.json").read_text())
        assert m["stage"] == s and (ds / s / f"{s}.rrd").is_file()
    dmp = json.loads((ds / "dmp" / "manifest.json").read_text())["metrics"]
    al = json.loads((ds / "dtw_align" / "manifest.json").read_text())["metrics"]
    assert al["summary"]["demos"] == 3
    gmm = json.loads((ds / "gmm_gmr" / "manifest.json").read_text())["metrics"]
    # the DMP adds next to nothing to the GMR's error (K = 20 Gaussians over a fast shake: ~0.1 rad)
    # and ends on its goal
    assert dmp["summary"]["rmse_to_demo_mean"] <= 1.05 * gmm["summary"]["rmse_to_demo_mean"] + 1e-3
    assert gmm["summary"]["rmse_to_demo_mean"] < 0.15
    assert dmp["summary"]["final_goal_error"] < 1e-3
    assert set(dmp["dtw_to_each_demo"]) == {"shake", "shake_demo1", "shake_demo2"}
    report = json.loads((ds / "report.json").read_text())
    assert [s["stage"] for s in report["stages"]] == stages
    with np.load(ds / "dmp" / "dmp.npz", allow_pickle=False) as z:
        x = z["r0_x"]
    assert x.shape[1] == 7 and np.isfinite(x).all()
    code, stdout, _ = run_lfd("status", TEST_DATASETS / "kuka_shake", "--out", out)
    assert [ln.split()[1] for ln in stdout.splitlines()] == ["cached"] * 7


def test_kinect_hand_path_whole_chain(tmp_path, run_lfd):
    shared("kinect_v2", "microsoft_labanotation")
    code, _, err = run_lfd("run", TEST_DATASETS / "kinect_hand_path", "--out", tmp_path)
    assert code == 0, err
    dmp = json.loads((tmp_path / "kinect_hand_path" / "dmp" / "manifest.json").read_text())["metrics"]
    assert dmp["summary"]["final_goal_error"] < 1e-3

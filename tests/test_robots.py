"""Robot models: URDFs found where the packages install them, limits read from them, real recordings
inside them."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import TEST_DATASETS, shared

from pipeline.runner import Runner
from stages.graph import PIPELINE
from stages.robots import joint_limits, urdf_path


def test_urdfs_and_limits():
    iiwa = joint_limits("kuka_iiwa")
    assert [n for n in iiwa] == [f"lbr_iiwa_joint_{i}" for i in range(1, 8)]
    assert iiwa["lbr_iiwa_joint_2"].upper == pytest.approx(np.deg2rad(120), abs=1e-9)
    baxter = joint_limits("baxter")
    arm = [f"left_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]
    assert all(a in baxter for a in arm)
    assert baxter["left_s0"].lower == pytest.approx(-1.70167993878, abs=1e-6)
    assert urdf_path("baxter").suffix == ".urdf"
    with pytest.raises(ValueError, match="Expected robot 'kuka_iiwa' or 'baxter', got 'r2d2'"):
        urdf_path("r2d2")


@pytest.mark.parametrize("dataset,robot", [("kuka_shake", "kuka_iiwa"), ("baxter_greet", "baxter")])
def test_real_recordings_stay_inside_the_urdf_limits(tmp_path, dataset, robot):
    shared()
    r = Runner(PIPELINE, TEST_DATASETS / dataset, tmp_path)
    r.run(only="ingest")
    demos = r.refs["demos"].get()
    lim = joint_limits(robot)
    for c, ch in enumerate(demos.channels):
        if ch not in lim:  # grippers
            continue
        for d in demos.demos:
            assert lim[ch].lower - 1e-3 <= d.values[:, c].min() and d.values[:, c].max() <= lim[ch].upper + 1e-3

"""lfd lock / lfd verify: a locked dataset recomputed from nothing reproduces every stage bit for bit; a change
is reported with the stage, the output, the array and its first differing index, exit 3."""

from __future__ import annotations

import json

import numpy as np
from conftest import LASA_LINE, write_dataset

from pipeline.lock import _first_difference

LASA = LASA_LINE


def test_a_locked_dataset_verifies_and_a_changed_one_names_where(tmp_path, run_lfd):
    folder = write_dataset(tmp_path / "d", LASA)
    out = tmp_path / "out"
    code, _, err = run_lfd("lock", folder, "--out", out)
    assert code == 0, err
    doc = json.loads((folder / "lfd.lock").read_text())
    assert set(doc["stages"]) >= {"ingest", "dmp", "playback"} and doc["environment"]["simd"]
    assert doc["stages"]["dmp"]["recordings"]["dmp.rrd"]
    code, _, err = run_lfd("verify", folder, "--out", out)
    assert code == 0 and "every stage reproduced bit for bit" in err, err

    (folder / "dataset.toml").write_text(LASA.replace("n_components = 5", "n_components = 4"))
    code, _, err = run_lfd("verify", folder, "--out", out)
    assert code == 3, err
    assert "differs: gmm_gmr: cache key differs" in err
    assert "differs: gmm_gmr: output gmm (gmm.npz) differs: array" in err and "first at index" in err
    assert "differs: ingest" not in err  # upstream of the change: identical


def test_first_difference_names_array_and_index(tmp_path):
    a, b = np.zeros((3, 4)), np.zeros((3, 4))
    b[2, 1] = 1e-12
    np.savez(tmp_path / "a.npz", x=a, n=np.array([np.nan]))
    np.savez(tmp_path / "b.npz", x=b, n=np.array([np.nan]))
    assert _first_difference(tmp_path / "a.npz", tmp_path / "b.npz").startswith("array x, first at index (2, 1)")
    np.savez(tmp_path / "c.npz", x=a, n=np.array([np.nan]))
    assert "equal" in _first_difference(tmp_path / "a.npz", tmp_path / "c.npz")  # NaN equals NaN here


def test_a_recording_does_not_depend_on_which_stages_ran_before_it_in_the_process(tmp_path, run_lfd):
    """Rerun keeps set_time per thread: bic_select's "K" timeline once leaked onto the stages recorded after it
    in the same process, so a run split in two gave other recordings than one run."""
    from pipeline.recording import content_hash

    folder = write_dataset(tmp_path / "d", LASA)
    assert run_lfd("run", folder, "--out", tmp_path / "one")[0] == 0
    assert run_lfd("run", folder, "--out", tmp_path / "two", "--only", "bic_select")[0] == 0
    assert run_lfd("run", folder, "--out", tmp_path / "two")[0] == 0
    for stage in ("gmm_gmr", "dmp", "playback"):
        a = content_hash(tmp_path / "one" / "d" / stage / f"{stage}.rrd")
        assert a == content_hash(tmp_path / "two" / "d" / stage / f"{stage}.rrd"), stage

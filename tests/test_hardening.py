"""Hostile inputs and faults (issue 13's classes): every one is refused with exit 2 and one message naming the
file and the line or key, or accepted correctly; nothing half-written stays; a tampered cache is recomputed,
never trusted or imported from."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, write_dataset

LASA = '''robot = "kuka_iiwa"
space = "cartesian"
[source]
format = "lasa"
shape = "Line"
[params.bic_select]
k_max = 3
[params.gmm_gmr]
n_components = 5
'''


@pytest.mark.parametrize("bad, where", [
    ('[params.dtw_align]\nband = "0.1"\n', "params.dtw_align.band"),
    ('[params.bic_select]\nk_min = true\n', "params.bic_select.k_min"),
    ('[[scenarios]]\nname = "a"\nexpect = "success"\ntime_scale = 1e-9\n', "scenarios[0].time_scale"),
    ('[[scenarios]]\nname = "a"\nexpect = "success"\ngoal = [nan, 0.0]\n', "scenarios[0].goal[0]"),
    # found by tests/test_fuzz_config.py: a goal of 1e308 overflowed into NaN and crashed the JSON writer
    ('[[scenarios]]\nname = "a"\nexpect = "success"\ngoal = [1e308, 1e308]\n', "scenarios[0].goal[0]"),
])
def test_a_bad_setting_is_exit_2_naming_its_key(tmp_path, run_lfd, bad, where):
    toml = LASA.replace("[params.bic_select]\nk_max = 3\n", "") if "bic_select" in bad else LASA
    folder = write_dataset(tmp_path / "d", toml + bad)
    code, _, err = run_lfd("run", folder, "--out", tmp_path / "out")
    assert code == 2, err
    assert "Traceback" not in err and "dataset.toml:" in err and where.split("[")[0].split(".")[-1] in err


def test_a_toml_that_is_not_utf8_names_its_line(tmp_path, run_lfd):
    folder = tmp_path / "d"
    folder.mkdir()
    (folder / "dataset.toml").write_bytes(LASA.encode() + b"# caf\xe9\n")
    code, _, err = run_lfd("run", folder, "--out", tmp_path / "out")
    assert code == 2 and "dataset.toml:10: not UTF-8" in err, err


def test_numbers_with_underscores_are_refused_and_a_bom_is_read(tmp_path, run_lfd):
    from stages.ingest.tables import decode_text, numeric_table

    with pytest.raises(Exception, match=r"line 2, column 2 \(y\): expected a number, found '1_0'"):
        numeric_table("f.csv", [["0.1", "2"], ["0.2", "1_0"]], [1, 2], ["x", "y"])
    assert decode_text("f.csv", "\ufeffa,b\n1,2\n".encode()) == [(1, "a,b"), (2, "1,2")]


def _lasa_run(tmp_path, run_lfd):
    folder = write_dataset(tmp_path / "d", LASA)
    code, _, err = run_lfd("run", folder, "--out", tmp_path / "out", "--only", "dmp")
    assert code == 0, err
    return folder, tmp_path / "out" / "d"


def test_a_tampered_manifest_is_recomputed_and_its_types_never_imported(tmp_path, run_lfd):
    folder, out = _lasa_run(tmp_path, run_lfd)
    (out / "dmp" / "manifest.json").write_text("[]")
    code, _, err = run_lfd("run", folder, "--out", tmp_path / "out", "--only", "dmp")
    assert code == 0 and "dmp (its manifest.json is unreadable or incomplete)" in err, err
    m = json.loads((out / "gmm_gmr" / "manifest.json").read_text())
    for o in m["outputs"].values():
        o["type"] = "antigravity:fly"  # importing it would be a bug (and a way in)
    (out / "gmm_gmr" / "manifest.json").write_text(json.dumps(m))
    code, _, err = run_lfd("run", folder, "--out", tmp_path / "out", "--only", "dmp", "--force")
    assert code == 0 and "antigravity" not in err, err


def test_leftovers_of_a_killed_run_are_removed(tmp_path, run_lfd):
    folder, out = _lasa_run(tmp_path, run_lfd)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    (out / f".dmp.tmp-{dead}").mkdir()
    (out / f".dmp.tmp-{dead}" / "half.npz").write_bytes(b"\0" * 10)
    (out / f".ingest.old-{dead}").mkdir()
    code, _, err = run_lfd("run", folder, "--out", tmp_path / "out", "--only", "dmp")
    assert code == 0, err
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_out_naming_a_file_is_exit_2(tmp_path, run_lfd):
    folder = write_dataset(tmp_path / "d", LASA)
    (tmp_path / "afile").write_text("x")
    code, _, err = run_lfd("run", folder, "--out", tmp_path / "afile")
    assert code == 2 and "Traceback" not in err and "afile" in err, err


def test_two_runs_of_one_dataset_wait_for_each_other(tmp_path):
    folder = write_dataset(tmp_path / "d", LASA)
    lfd = str(Path(sys.executable).with_name("lfd"))
    cmd = [lfd, "run", str(folder), "--out", str(tmp_path / "out"), "--only", "dmp"]
    a = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    b = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    ea, eb = a.communicate(timeout=300)[1], b.communicate(timeout=300)[1]
    assert a.returncode == 0 and b.returncode == 0, ea + eb
    # one computed every stage; the other waited for it, then found them all cached (without the lock both
    # would compute, and race for the stage folders)
    assert "run    " not in ea or "run    " not in eb, ea + eb
    out = tmp_path / "out" / "d"
    assert all((out / s / "manifest.json").exists() for s in ("ingest", "dtw_align", "dmp"))
    assert not [p for p in out.iterdir() if ".tmp-" in p.name or ".old-" in p.name]


def test_a_cached_run_on_a_folder_it_cannot_write_still_reports(tmp_path, run_lfd, monkeypatch):
    from pipeline import runner as rn
    from stages.graph import PIPELINE

    folder, out = _lasa_run(tmp_path, run_lfd)
    real = rn._write_json_atomic

    def read_only(path, obj):
        if Path(path).name == "report.json":
            raise PermissionError(13, "Permission denied", str(path))
        return real(path, obj)

    monkeypatch.setattr(rn, "_write_json_atomic", read_only)
    r = rn.Runner(PIPELINE, folder, tmp_path / "out")
    states = r.run(only="dmp")
    assert all(s.status == "cached" for s in states) and r.report["dataset"] == "d"
    r2 = rn.Runner(PIPELINE, folder, tmp_path / "out")
    with pytest.raises(rn.OutputError, match="report.json: cannot write it"):
        r2.run(only="dmp", force=True)
    assert os.path.exists(out / "dmp" / "manifest.json")


def test_a_held_joint_beyond_its_limits_is_exit_2(tmp_path, run_lfd):
    demo = ROOT / "datasets" / "baxter_obstacle" / "demo_1.csv"
    toml = (f'robot = "baxter"\nspace = "joint"\n[source]\nformat = "kinect_csv"\nfiles = ["{demo}"]\n'
            'allow_outside = true\n[params.joint_angles]\nfixed = { w2 = 100.0 }\n')
    folder = write_dataset(tmp_path / "d", toml)
    code, _, err = run_lfd("run", folder, "--out", tmp_path / "out")
    assert code == 2 and "dataset.toml:8: key 'params.joint_angles.fixed.w2'" in err and "limits" in err, err


def _kinect_seconds(tmp_path):
    """A real generated capture whose timestamps were written in seconds instead of 100 ns ticks."""
    lines = (ROOT / "datasets" / "baxter_obstacle" / "demo_1.csv").read_text().splitlines()
    out = []
    for ln in lines:
        f = ln.split(",")
        f[0] = repr(int(f[0]) * 1e-7)  # seconds, read as ticks: 10^7 times too fast
        out.append(",".join(f))
    return "\n".join(out) + "\n"


def test_implausible_recordings_are_refused_naming_file_and_line(tmp_path, run_lfd):
    head = 'robot = "baxter"\nspace = "joint"\n[source]\nformat = "kinect_csv"\nfiles = ["a.csv"]\n'
    folder = write_dataset(tmp_path / "k", head, {"a.csv": _kinect_seconds(tmp_path)})
    code, _, err = run_lfd("run", folder, "--out", tmp_path / "out", "--only", "ingest")
    assert code == 2 and "a.csv" in err and "not a recording rate" in err and "100 ns ticks" in err, err

    import re

    from conftest import shared

    shake = shared("kuka_iiwa14", "handguiding", "shake.txt").read_text().splitlines()
    k = 10  # the iiwa's angles written in degrees on one line: its joints x 57.3
    vals = [float(x) for x in re.search(r"\[(.*)\]", shake[k]).group(1).split(",")]
    shake[k] = re.sub(r"\[.*\]", "[" + ", ".join(f"{np.degrees(x):.5f}" for x in vals) + "]", shake[k])
    folder = write_dataset(tmp_path / "deg", 'robot = "kuka_iiwa"\nspace = "joint"\n[source]\nformat = "kuka_fri"\n'
                           'files = ["shake.txt"]\n', {"shake.txt": "\n".join(shake) + "\n"})
    code, _, err = run_lfd("run", folder, "--out", tmp_path / "out", "--only", "ingest")
    assert code == 2 and f"shake.txt, line {k + 1}" in err and "degrees" in err, err


@pytest.mark.parametrize("cut", [1, 10, 100])
def test_a_truncated_mcap_is_exit_2_naming_the_file(tmp_path, run_lfd, cut):
    import io

    from stages.ingest import mcap_io

    buf = io.BytesIO()
    t = np.arange(50) * 0.01
    mcap_io.write_mcap(buf, "/joint_states", mcap_io.JOINT_STATE, t, np.c_[0.5 * np.sin(t), 0.5 * np.cos(t)],
                       names=["left_s0", "left_s1"])
    toml = 'robot = "baxter"\nspace = "joint"\n[source]\nformat = "mcap"\nfiles = ["a.mcap"]\ntopic = "/joint_states"\n'
    folder = write_dataset(tmp_path / "d", toml, {"a.mcap": buf.getvalue()[:-cut]})
    code, _, err = run_lfd("run", folder, "--out", tmp_path / "out", "--only", "ingest")
    assert code == 2 and "a.mcap: truncated or corrupt MCAP" in err and "Traceback" not in err, err
    assert not (tmp_path / "out" / "d" / "ingest").exists()


def test_two_files_with_one_stem_are_both_named(tmp_path, run_lfd):
    rows = "time,x,y\n" + "".join(f"{k * 0.01},{k * 0.01},{k * 0.02}\n" for k in range(6))
    toml = 'robot = "kuka_iiwa"\nspace = "cartesian"\n[source]\nformat = "csv"\nfiles = ["s*/d.csv"]\n'
    folder = write_dataset(tmp_path / "d", toml, {"s1/d.csv": rows, "s2/d.csv": rows})
    code, _, err = run_lfd("run", folder, "--out", tmp_path / "out", "--only", "ingest")
    assert code == 2 and "s1/d.csv and" in err and "s2/d.csv: both give the demo name 'd'" in err, err


def test_one_and_two_threads_give_the_same_bits(tmp_path, run_lfd):
    """Every stage's outputs (arrays and recordings by content) are identical with --jobs 1 and --jobs 2."""
    from pipeline.recording import content_hash

    folder = ROOT / "datasets" / "baxter_obstacle"
    hashes = []
    for jobs in ("1", "2"):
        out = tmp_path / f"j{jobs}"
        code, _, err = run_lfd("run", folder, "--out", out, "--jobs", jobs, "--only", "dmp")
        assert code == 0, err
        per = {}
        for m in sorted((out / "baxter_obstacle").glob("*/manifest.json")):
            man = json.loads(m.read_text())
            per[m.parent.name] = ({k: v["content_hash"] for k, v in man["outputs"].items()},
                                  [content_hash(p) for p in sorted(m.parent.glob("*.rrd"))])
        hashes.append(per)
    assert hashes[0] == hashes[1]

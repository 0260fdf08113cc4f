"""The command line as a user meets it: fast help, lazy imports, status wording, the main job twice."""

from __future__ import annotations

import json
import subprocess
import sys

from conftest import ROOT, write_dataset


def test_help_imports_nothing_heavy():
    code = ("import sys, pipeline.cli; heavy = [m for m in ('numpy', 'rerun', 'pydantic', 'stages', 'mcap', "
            "'pybullet', 'sklearn') if m in sys.modules]; print(heavy)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert p.stdout.strip() == "[]"


def test_help_lists_the_commands(run_lfd):
    code, out, _ = run_lfd("--help")
    assert code == 0 and all(c in out for c in ("run", "status", "view"))
    code, out, _ = run_lfd("run", "--help")
    assert code == 0 and all(o in out for o in ("--out", "--only", "--force", "--jobs"))


def test_python_dash_m_pipeline_works():
    p = subprocess.run([sys.executable, "-m", "pipeline", "--help"], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0 and "status" in p.stdout


def test_main_job_twice_recomputes_nothing_and_status_says_why(tmp_path, run_lfd):
    out = tmp_path / "out"
    code, _, err = run_lfd("run", "datasets/lasa_sine", "--out", out)
    assert code == 0, err
    m1 = (out / "lasa_sine" / "ingest" / "manifest.json").read_bytes()
    code, _, err = run_lfd("run", "datasets/lasa_sine", "--out", out)
    stages = ("ingest", "joint_angles", "dtw_align", "bic_select", "gmm_gmr", "dmp", "playback")
    assert code == 0 and all(f"cached {s}" in err for s in stages)
    assert "run " not in err
    assert (out / "lasa_sine" / "ingest" / "manifest.json").read_bytes() == m1
    code, stdout, _ = run_lfd("status", "datasets/lasa_sine", "--out", out)
    assert code == 0 and stdout.split() == [w for s in stages for w in (s, "cached")]
    report = json.loads((out / "lasa_sine" / "report.json").read_text())
    assert [s["name"] for s in report["scenarios"]] == ["reproduce", "new_goal", "vertical", "vertical_5x"]
    # every scenario judged by playback and met (vertical_5x is expected to break A2's rated speed, and does)
    assert report["all_met"] is True and report["unjudged"] == 0
    got = {s["name"]: s["verdict"] for s in report["scenarios"]}
    assert got["vertical_5x"]["outcome"] == "failure" and "lbr_iiwa_joint_2" in got["vertical_5x"]["reason"]
    for name in ("reproduce", "vertical"):
        f = got[name]["figures"]
        assert f["tip_rmse_in_plane_m"] < 5e-4 and f["tip_max_normal_m"] < 1e-3
    assert report["stages"][0]["status"] == "cached"


def test_status_of_a_stale_stage_names_the_parameter(tmp_path, run_lfd):
    folder = write_dataset(tmp_path / "d", 'robot = "baxter"\nspace = "joint"\n[source]\nformat = "baxter_csv"\n'
                           'files = ["a.csv"]\n', {"a.csv": "time,left_s0\n0,1\n0.01,2\n0.02,2\n"})
    out = tmp_path / "out"
    assert run_lfd("status", folder, "--out", out)[1].splitlines()[0].split() == ["ingest", "missing", "never", "run"]
    assert run_lfd("run", folder, "--out", out)[0] == 0
    (folder / "dataset.toml").write_text((folder / "dataset.toml").read_text() + "[params.ingest]\ngap_factor = 3\n")
    code, stdout, _ = run_lfd("status", folder, "--out", out)
    assert stdout.splitlines()[:2] == ["ingest         stale    parameter changed: params.ingest.gap_factor",
                                       "joint_angles   stale    upstream stage 'ingest' is stale"]


def test_several_datasets_in_one_run_and_bad_input_stops_at_its_dataset(tmp_path, run_lfd):
    good = write_dataset(tmp_path / "good", 'robot = "baxter"\nspace = "joint"\n[source]\nformat = "baxter_csv"\n'
                         'files = ["a.csv"]\n', {"a.csv": "time,left_s0\n0,1\n0.01,2\n0.02,2\n"})
    bad = write_dataset(tmp_path / "bad", 'robot = "baxter"\nspace = "joint"\n[source]\nformat = "baxter_csv"\n'
                        'files = ["a.csv"]\n', {"a.csv": "time,left_s0\n0,1\n0.01,x\n"})
    out = tmp_path / "out"
    code, _, err = run_lfd("run", good, tmp_path / "good", "--out", out)  # twice: the second is all cached
    assert code == 0 and err.count("outputs in") == 2 and "cached dmp" in err
    code, _, err = run_lfd("run", good, bad, good, "--out", out)
    assert code == 2 and err.count("outputs in") == 1 and "a.csv" in err
    assert (out / "good" / "dmp" / "manifest.json").exists() and not (out / "bad" / "ingest").exists()


def test_view_without_recordings_is_a_clear_error(tmp_path, run_lfd):
    code, _, err = run_lfd("view", "datasets/lasa_sine", "--out", tmp_path / "none")
    assert code == 2 and "no recordings under" in err


def test_status_elsewhere_says_where_it_looked(tmp_path, run_lfd):
    code, stdout, err = run_lfd("status", ROOT / "datasets" / "lasa_sine", "--out", tmp_path / "nowhere")
    assert code == 0 and stdout.split()[:2] == ["ingest", "missing"]
    assert f"looked in {tmp_path / 'nowhere' / 'lasa_sine'}" in err and "--out decides" in err

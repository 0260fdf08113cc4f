"""The runner's cache rules: keys, staleness with reasons, downstream invalidation, atomic entries."""

from __future__ import annotations

import json

import chain_graph
import numpy as np
import pytest
from chain_graph import CALLS, PIPELINE
from conftest import write_dataset

from contract.errors import ConfigError, InputError
from pipeline.graph import PipelineSpec, StageSpec
from pipeline.hashing import hash_arrays
from pipeline.runner import Runner, StageFailure


@pytest.fixture(autouse=True)
def reset():
    for k in CALLS:
        CALLS[k] = 0
    chain_graph.FAIL_IN.clear()


@pytest.fixture
def ds(tmp_path):
    return write_dataset(tmp_path / "ds", 'label = "x"\n[params.b]\nfactor = 2.0\n', {"n.txt": "1\n2\n3\n"})


def run(ds, out, pipeline=PIPELINE, **kw):
    r = Runner(pipeline, ds, out)
    states = r.run(**kw)
    return r, {s.spec.name: s.status for s in states}


def status(ds, out, pipeline=PIPELINE):
    return {s.spec.name: (s.status, s.reason) for s in Runner(pipeline, ds, out).status()}


def test_second_run_recomputes_nothing(ds, tmp_path):
    r, st = run(ds, tmp_path / "o")
    assert st == {"a": "ran", "b": "ran", "c": "ran"}
    assert r.refs["vc"].get().v[0] == 12.0
    before = {p: p.read_bytes() for p in (tmp_path / "o" / "ds").rglob("manifest.json")}
    _, st = run(ds, tmp_path / "o")
    assert st == {"a": "cached", "b": "cached", "c": "cached"}
    assert CALLS == {"a": 1, "b": 1, "c": 1}
    assert {p: p.read_bytes() for p in before} == before
    assert {k: v[0] for k, v in status(ds, tmp_path / "o").items()} == {"a": "cached", "b": "cached", "c": "cached"}


def test_changing_a_parameter_reruns_that_stage_and_below(ds, tmp_path):
    run(ds, tmp_path / "o")
    (ds / "dataset.toml").write_text('label = "x"\n[params.b]\nfactor = 3.0\n')
    s = status(ds, tmp_path / "o")
    assert s["a"] == ("cached", "")
    assert s["b"] == ("stale", "parameter changed: params.b.factor")
    assert s["c"][0] == "stale" and "upstream stage 'b' is stale" in s["c"][1]
    r, st = run(ds, tmp_path / "o")
    assert st == {"a": "cached", "b": "ran", "c": "ran"}
    assert r.refs["vc"].get().v[0] == 18.0


def test_a_change_that_leaves_outputs_equal_stops_there(ds, tmp_path):
    """Keys use the *content* of inputs: if b's output is unchanged, c stays cached."""
    run(ds, tmp_path / "o")
    (ds / "n.txt").write_text("1\n2\n3\n\n")  # same numbers, different bytes
    s = status(ds, tmp_path / "o")
    assert s["a"] == ("stale", "input changed: files")
    _, st = run(ds, tmp_path / "o")
    assert st == {"a": "ran", "b": "cached", "c": "cached"}


def test_dataset_key_a_stage_reads_enters_its_key(ds, tmp_path):
    run(ds, tmp_path / "o")
    (ds / "dataset.toml").write_text('label = "y"\n[params.b]\nfactor = 2.0\n')
    assert status(ds, tmp_path / "o")["a"] == ("stale", "dataset key changed: label")


def test_version_bump_makes_stale(ds, tmp_path):
    run(ds, tmp_path / "o")
    p2 = PipelineSpec(PIPELINE.app_id, PIPELINE.config_model, PIPELINE.external, chain_graph.stages(version_b=2),
                      packages=PIPELINE.packages)
    assert status(ds, tmp_path / "o", p2)["b"] == ("stale", "stage version 1 -> 2")


def test_tampered_output_is_stale(ds, tmp_path):
    run(ds, tmp_path / "o")
    npz = tmp_path / "o" / "ds" / "b" / "vb.npz"
    np.savez(npz, v=np.array([0.0]))
    assert status(ds, tmp_path / "o")["b"] == ("stale", "output file vb.npz changed on disk")
    npz.unlink()
    assert status(ds, tmp_path / "o")["b"] == ("stale", "output file vb.npz is missing")
    _, st = run(ds, tmp_path / "o")
    assert st["b"] == "ran" and st["c"] == "cached"


def test_only_and_force(ds, tmp_path):
    _, st = run(ds, tmp_path / "o", only="b")
    assert st == {"a": "ran", "b": "ran"} and not (tmp_path / "o" / "ds" / "c").exists()
    _, st = run(ds, tmp_path / "o", only="b", force=True)
    assert st == {"a": "cached", "b": "ran"}
    with pytest.raises(ConfigError, match="unknown stage 'z'"):
        run(ds, tmp_path / "o", only="z")


def test_manifest_contents(ds, tmp_path):
    run(ds, tmp_path / "o")
    m = json.loads((tmp_path / "o" / "ds" / "a" / "manifest.json").read_text())
    assert m["stage"] == "a" and m["version"] == 1 and len(m["key"]) == 64
    assert {"numpy", "pydantic"} <= set(m["libraries"])  # what chain_graph imports
    assert set(m["code_modules"]) == {"chain_graph"} and m["code_hash"]
    assert m["params"] == {"offset": 0.0} and m["config"] == {"label": "x"}
    assert set(m["inputs"]) == {"files"} and set(m["outputs"]) == {"va"}
    assert set(m["files"]) == {"va.npz", "va.json"} and all(len(h) == 64 for h in m["files"].values())
    assert m["metrics"]["summary"] == {"n": 3} and m["seconds"] >= 0


@pytest.mark.parametrize("stage,exc", [("a", KeyboardInterrupt), ("b", StageFailure)])
def test_interrupted_or_failing_stage_leaves_no_half_entry(ds, tmp_path, stage, exc):
    run(ds, tmp_path / "o")
    (ds / "dataset.toml").write_text('label = "x"\n[params.a]\noffset = 1.0\n[params.b]\nfactor = 2.0\n')
    old = (tmp_path / "o" / "ds" / stage / "manifest.json").read_bytes()
    chain_graph.FAIL_IN.add(stage)
    with pytest.raises(exc):
        run(ds, tmp_path / "o")
    names = sorted(p.name for p in (tmp_path / "o" / "ds").iterdir())
    assert names == ["a", "b", "c", "report.json"]  # no .tmp folders left behind
    assert (tmp_path / "o" / "ds" / stage / "manifest.json").read_bytes() == old


def test_bad_input_in_a_stage_is_input_error(ds, tmp_path):
    (ds / "n.txt").write_text("1\nx\n")
    with pytest.raises(InputError, match=r"n\.txt, line 2: expected a number, found 'x'"):
        run(ds, tmp_path / "o")
    assert not (tmp_path / "o" / "ds" / "a").exists()


def test_graph_is_checked_before_any_work(ds, tmp_path):
    bad = PipelineSpec("t", PIPELINE.config_model, ("files",), packages=PIPELINE.packages, stages=(
        StageSpec("a", 1, "chain_graph:stage_a", ("files",), {"va": "chain_graph:Vec"}, config=("label",)),
        StageSpec("c", 1, "chain_graph:stage_c", ("vb",), {"vc": "chain_graph:Vec"}),
        StageSpec("b", 1, "chain_graph:stage_b", ("va",), {"vb": "chain_graph:Vec"}),
    ))
    with pytest.raises(ConfigError, match=r"stage 'c' needs \['vb'\], which no earlier stage produces"):
        Runner(bad, ds, tmp_path / "o")
    missing = PipelineSpec("t", PIPELINE.config_model, ("files",), PIPELINE.stages[:2])
    with pytest.raises(ConfigError, match=r"parameter sections \['a', 'b', 'c'\] do not match the stages \['a', 'b'\]"):
        Runner(missing, ds, tmp_path / "o")
    assert CALLS == {"a": 0, "b": 0, "c": 0} and not (tmp_path / "o").exists()


def test_array_hash_covers_dtype_and_shape():
    a = np.arange(6, dtype=np.int64)
    assert hash_arrays({"a": a}) != hash_arrays({"a": a.astype(np.float64)})
    assert hash_arrays({"a": a}) != hash_arrays({"a": a.reshape(2, 3)})
    assert hash_arrays({"a": a}) != hash_arrays({"b": a})
    assert hash_arrays({"a": a}, {"m": 1}) != hash_arrays({"a": a}, {"m": 2})
    assert hash_arrays({"a": a, "b": a}) == hash_arrays({"b": a, "a": a.copy()})


def test_raw_files_are_read_only_when_needed(ds, tmp_path):
    """Constructing a runner (what `lfd view` does) reads no raw file; status and run do, and say which is
    missing."""
    run(ds, tmp_path / "o")
    (ds / "n.txt").unlink()
    r = Runner(PIPELINE, ds, tmp_path / "o")
    assert r.out_dir == tmp_path / "o" / "ds"
    with pytest.raises(ConfigError, match=r"'\*\.txt' matches no file"):
        r.status()


def test_report_numbers_stay_numbers(ds, tmp_path):
    r, _ = run(ds, tmp_path / "o")
    report = json.loads((tmp_path / "o" / "ds" / "report.json").read_text())
    assert all(isinstance(s["seconds"], float) for s in report["stages"])
    from pipeline.runner import _json_value

    assert json.dumps({"k": np.int64(3), "x": np.float32(0.5), "a": np.arange(2)}, default=_json_value) == \
        '{"k": 3, "x": 0.5, "a": [0, 1]}'

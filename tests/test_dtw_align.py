"""The dtw_align stage: references (first, medoid, DBA), resampling onto the reference, and DBA against
tslearn's, on LASA demos and random walks."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import ROOT, write_dataset
from hypothesis import given, settings
from hypothesis import strategies as st

from kernels.dtw import dtw_distance, dtw_path
from pipeline.runner import Runner
from stages import dtw_align
from stages.dtw_align.align import dba, distance_matrix, medoid, project
from stages.graph import PIPELINE
from stages.schema import DtwAlignParams


@pytest.fixture(scope="module")
def lasa_demos(tmp_path_factory):
    r = Runner(PIPELINE, ROOT / "datasets" / "lasa_sine", tmp_path_factory.mktemp("o"))
    r.run(only="ingest")
    return r.refs["demos"].get()


def test_first_reference_as_in_the_paper(lasa_demos):
    out, metrics = dtw_align.run(lasa_demos, params=DtwAlignParams())
    al = out["alignment"]
    assert al.reference_demo == "Sine_0" and al.aligned.shape == (7, 1000, 2)
    np.testing.assert_array_equal(al.aligned[0], lasa_demos.demos[0].values)  # the reference onto itself
    np.testing.assert_array_equal(al.time, lasa_demos.demos[0].time)
    assert al.costs[0] == 0
    for k, d in enumerate(lasa_demos.demos):
        np.testing.assert_allclose(al.costs[k], dtw_distance(al.ref_values, d.values), rtol=1e-12)
        # the warped time runs forward: the alignment is monotone
        assert np.all(np.diff(al.warped_time[k]) >= 0)
    np.testing.assert_allclose(al.distances, al.distances.T)
    assert np.all(np.diag(al.distances) == 0)
    # aligning brings the demos closer to the reference sample by sample
    raw_err = np.mean([np.mean((d.values[:1000] - al.ref_values) ** 2) for d in lasa_demos.demos[1:]])
    al_err = np.mean((al.aligned[1:] - al.ref_values) ** 2)
    assert al_err < raw_err
    assert metrics["summary"]["reference"] == "first"


def test_medoid_is_the_least_total_cost(lasa_demos):
    out, _ = dtw_align.run(lasa_demos, params=DtwAlignParams(reference="medoid"))
    al = out["alignment"]
    series = [d.values for d in lasa_demos.demos]
    totals = [sum(dtw_distance(a, b) for b in series) for a in series]
    assert al.reference_demo == lasa_demos.demos[int(np.argmin(totals))].name


def test_dba_cost_never_rises_and_beats_its_start(lasa_demos):
    out, metrics = dtw_align.run(lasa_demos, params=DtwAlignParams(reference="dba", dba_iterations=10))
    al = out["alignment"]
    h = np.asarray(al.dba_history)
    assert len(h) >= 2 and np.all(np.diff(h) <= 1e-12 * h[0])
    assert h[-1] < h[0]
    assert metrics["dba"]["iterations"] >= 1
    np.testing.assert_allclose(al.costs.sum(), h[-1], rtol=1e-9)


def test_dba_equals_tslearn():
    tslearn_bary = pytest.importorskip("tslearn.barycenters")
    rng = np.random.default_rng(0)
    X = [np.cumsum(rng.normal(size=(50 + 5 * k, 2)), axis=0) for k in range(4)]
    for it in (1, 3, 5):
        ours = dba(X, X[1], iterations=it, tol=0).barycenter
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            theirs = tslearn_bary.dtw_barycenter_averaging(X, barycenter_size=len(X[1]), init_barycenter=X[1],
                                                           max_iter=it, tol=-1)
        np.testing.assert_allclose(ours, theirs, atol=1e-10)


@settings(max_examples=50, deadline=None)
@given(st.integers(2, 40), st.integers(2, 40), st.integers(0, 2**32 - 1))
def test_projection_keeps_one_sample_per_reference_index(n, m, seed):
    rng = np.random.default_rng(seed)
    x, y = rng.normal(size=(n, 2)), rng.normal(size=(m, 2))
    p, _ = dtw_path(x, y)
    a = project(n, p, y)
    assert a.shape == (n, 2)
    for i in range(n):
        np.testing.assert_allclose(a[i], y[p[p[:, 0] == i, 1]].mean(axis=0))
    np.testing.assert_array_equal(project(m, np.stack([np.arange(m)] * 2, 1), y), y)


def test_distance_matrix_with_threads_equals_serial():
    rng = np.random.default_rng(3)
    X = [rng.normal(size=(80 + k, 3)) for k in range(5)]
    np.testing.assert_array_equal(distance_matrix(X, jobs=2), distance_matrix(X, jobs=1))
    assert medoid(distance_matrix(X)) == int(np.argmin(distance_matrix(X).sum(1)))


def test_standardize_aligns_in_pooled_units_outputs_in_si(lasa_demos):
    out, _ = dtw_align.run(lasa_demos, params=DtwAlignParams(standardize=True, band=0.2))
    al = out["alignment"]
    np.testing.assert_array_equal(al.ref_values, lasa_demos.demos[0].values)
    assert al.aligned.shape == (7, 1000, 2)


def test_only_the_changed_stage_reruns(tmp_path):
    folder = write_dataset(tmp_path / "d", (ROOT / "datasets" / "lasa_sine" / "dataset.toml").read_text())
    r = Runner(PIPELINE, folder, tmp_path / "o")
    assert [s.status for s in r.run(only="dtw_align")] == ["ran", "ran", "ran"]
    (folder / "dataset.toml").write_text((folder / "dataset.toml").read_text()
                                         + '\n[params.dtw_align]\nreference = "medoid"\n')
    states = Runner(PIPELINE, folder, tmp_path / "o").status()[:3]
    assert [(s.status, s.reason) for s in states] == [("cached", ""), ("cached", ""),
                                                      ("stale", "parameter changed: params.dtw_align.reference")]
    states = Runner(PIPELINE, folder, tmp_path / "o").run(only="dtw_align")
    assert [s.status for s in states] == ["cached", "cached", "ran"]


def test_band_fraction_and_cells_are_exclusive():
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="give band \\(a fraction\\) or band_cells \\(a width\\), not both"):
        DtwAlignParams(band=0.1, band_cells=5)

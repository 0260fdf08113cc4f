"""Round trips of the readers on random data (hypothesis): what a writer puts in, ingest gives back."""

from __future__ import annotations

import io

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from test_ingest_real import ntu_text

from stages.ingest import mcap_io
from stages.ingest.readers import read_kinect_csv, read_ntu_skeleton, write_kinect_csv

cases = st.tuples(st.integers(2, 60), st.integers(1, 9), st.integers(0, 2**32 - 1))


@settings(max_examples=30, deadline=None)
@given(cases, st.sampled_from(["zstd", "lz4", "none"]))
def test_mcap_joint_state_round_trip(c, compression):
    n, j, seed = c
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.001, 0.05, n)) - 0.001
    t -= t[0]
    q = rng.uniform(-3, 3, size=(n, j))
    names = [f"j{i}" for i in range(j)]
    buf = io.BytesIO()
    mcap_io.write_mcap(buf, "/js", mcap_io.JOINT_STATE, t, q, names=names, compression=compression)
    raw = mcap_io.read_mcap("m.mcap", "m", buf.getvalue(), "/js", names[::-1])
    np.testing.assert_array_equal(raw.values, q[:, ::-1])
    np.testing.assert_allclose(raw.time, t, atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(cases)
def test_kinect_csv_round_trip(c):
    n, _, seed = c
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 30.0
    pos = rng.uniform(-2, 4, size=(n, 25, 3)).round(6)
    st_ = rng.integers(0, 3, size=(n, 25))
    raw = read_kinect_csv("k.csv", "k", write_kinect_csv(t, pos, st_, start_ticks=123456789))
    np.testing.assert_allclose(raw.time, t, atol=1e-7)
    np.testing.assert_array_equal(raw.values.reshape(n, 25, 3), pos)
    np.testing.assert_array_equal(raw.tracking, st_)


@settings(max_examples=30, deadline=None)
@given(cases)
def test_ntu_round_trip_with_missing_frames(c):
    n, _, seed = c
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-2, 4, size=(n, 25, 3)).round(5)
    st_ = rng.integers(0, 3, size=(n, 25))
    missing = set(rng.choice(n, size=n // 4, replace=False).tolist()) - {0}
    frames = [[] if f in missing else [("7", pos[f], st_[f])] for f in range(n)]
    raw = read_ntu_skeleton("a.skeleton", "a", ntu_text(frames).encode())
    keep = [f for f in range(n) if f not in missing]
    np.testing.assert_allclose(raw.values.reshape(-1, 25, 3), pos[keep], atol=1e-12)
    np.testing.assert_allclose(raw.time * 30.0, np.array(keep, float), atol=1e-9)
    assert raw.stats["frames_without_body"] == len(missing)

"""Property tests of the normalisation every demo goes through (hypothesis, fixed seeds via profiles)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from contract.errors import InputError
from stages.ingest.normalise import normalise
from stages.ingest.tables import RawDemo
from stages.schema import IngestParams

P = IngestParams()


def raw(t, v, tracking=None):
    t, v = np.asarray(t, float), np.asarray(v, float)
    # records: the file's line numbers (line 1 is a header)
    return RawDemo(name="d", source="d.csv", time=t, values=v, records=np.arange(2, len(t) + 2),
                   channels=tuple(f"c{i}" for i in range(v.shape[1])), units=("m",) * v.shape[1], kind="joint",
                   tracking=tracking)


series = st.tuples(st.integers(5, 200), st.integers(1, 7), st.integers(0, 2**32 - 1))


def make(n, c, seed, rate=100.0):
    rng = np.random.default_rng(seed)
    t = 3.7 + np.arange(n) / rate + rng.uniform(-0.1, 0.1, n) / rate  # jittered, still increasing
    v = np.cumsum(rng.normal(size=(n, c)), axis=0)
    return t, v, rng


@settings(max_examples=60, deadline=None)
@given(series)
def test_time_from_zero_strictly_increasing_values_kept(s):
    t, v, _ = make(*s)
    d = normalise(raw(t, v), P)
    assert d.time[0] == 0 and np.all(np.diff(d.time) > 0)
    np.testing.assert_allclose(d.time, t - t[0])
    np.testing.assert_array_equal(d.values, v)
    assert d.stats["duplicates_removed"] == 0 and d.stats["dropped_frames"] == 0


@settings(max_examples=60, deadline=None)
@given(series, st.integers(1, 5))
def test_repeated_samples_are_removed_and_counted(s, k):
    t, v, rng = make(*s)
    at = np.sort(rng.choice(np.arange(1, len(t)), size=min(k, len(t) - 1), replace=False))
    t2 = np.insert(t, at, t[at - 1] + 1e-5)  # a repeat of the previous row, 10 us later
    v2 = np.insert(v, at, v[at - 1], axis=0)
    d = normalise(raw(t2, v2), P)
    assert d.stats["duplicates_removed"] == len(at)
    np.testing.assert_array_equal(d.values, v)
    np.testing.assert_allclose(d.time, t - t[0])


@settings(max_examples=60, deadline=None)
@given(series, st.integers(1, 10))
def test_dropped_frames_are_counted_not_filled(s, m):
    n, c, seed = s
    t, v, rng = make(max(n, 3 * m + 3), c, seed)
    t = 2.0 + np.arange(len(t)) / 30.0  # regular 30 Hz
    drop = rng.choice(np.arange(1, len(t) - 1), size=m, replace=False)
    keep = np.setdiff1d(np.arange(len(t)), drop)
    d = normalise(raw(t[keep], v[keep]), P)
    assert d.stats["dropped_frames"] == m
    assert d.n_samples == len(keep)


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 30), st.integers(2, 30), st.integers(10, 100), st.integers(0, 2**32 - 1))
def test_trimming_keeps_one_still_sample_each_side(p, q, n, seed):
    rng = np.random.default_rng(seed)
    move = np.cumsum(rng.uniform(0.01, 0.1, size=(n, 2)), axis=0)
    v = np.vstack([np.zeros((p, 2)), move, np.repeat(move[-1:], q, axis=0)])
    v[:p] += rng.uniform(-1e-4, 1e-4, size=(p, 2))  # sensor noise below the tolerance
    t = np.arange(len(v)) * 0.01
    d = normalise(raw(t, v), IngestParams(trim_still=True, still_tolerance=1e-3))
    # The still segment at the end is move[-1] and its q repeats: the first of them is kept.
    assert d.stats["trimmed_start"] == p - 1 and d.stats["trimmed_end"] == q
    assert d.n_samples == n + 1 and d.time[0] == 0


def test_backwards_time_names_the_line():
    with pytest.raises(InputError, match=r"d\.csv, line 5: time runs backwards \(0\.015000 s after 0\.020000 s\)"):
        normalise(raw([0, 0.01, 0.02, 0.015], np.zeros((4, 1)) + np.arange(4)[:, None]), P)


def test_equal_times_with_different_values_is_an_error_even_with_dedup_off():
    same_time = r"line 4: time does not increase .*a different sample at the same time as line 3"
    with pytest.raises(InputError, match=same_time):
        normalise(raw([0, 0.01, 0.01], [[0], [1], [2]]), P)
    with pytest.raises(InputError, match=r"line 4: time does not increase .*a repeat of line 3"):
        normalise(raw([0, 0.01, 0.01], [[0], [1], [1]]), IngestParams(dedup=False))


def test_a_still_demo_cannot_be_trimmed_away():
    with pytest.raises(InputError, match="no channel moves more than"):
        normalise(raw(np.arange(10) * 0.1, np.zeros((10, 2))), IngestParams(trim_still=True))

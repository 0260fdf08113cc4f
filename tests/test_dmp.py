"""The DMP: reproduction, goal, time scaling, goal = start, spatial scaling, obstacles, scenario errors."""

from __future__ import annotations

import numpy as np
import pytest

from contract.errors import ConfigError
from stages.dmp import Primitive, scenario_rollout
from stages.schema import DmpParams, Scenario


def demo(n=800, T=4.0):
    t = np.linspace(0, T, n)
    s = t / T
    # starts and ends at rest, like a demonstration
    x = np.c_[-0.4 + 0.4 * s ** 2 * (3 - 2 * s), 0.1 * np.sin(2 * np.pi * s) * 16 * s ** 2 * (1 - s) ** 2]
    return t, x


def interp(r, t):
    return np.stack([np.interp(t, r.time, r.x[:, c]) for c in range(r.x.shape[1])], axis=1)


@pytest.mark.parametrize("encoding", ["rbf", "gmr"])
def test_reproduces_its_demo_and_reaches_the_goal(encoding):
    t, x = demo()
    p = DmpParams(encoding=encoding, control_rate_hz=200)
    prim = Primitive.from_trajectory(t, x, p) if encoding == "rbf" else \
        Primitive.from_demos(t, np.stack([x, x + 1e-4]), p, ref=x)
    r = prim.generate()
    err = np.sqrt(np.mean(np.sum((interp(r, t) - x) ** 2, axis=1)))
    assert err < (1e-4 if encoding == "rbf" else 1e-3)
    assert np.linalg.norm(r.x[-1] - x[-1]) < 1e-3
    assert r.time[-1] == pytest.approx(t[-1] * (1 + p.settle))


def test_a_demo_that_ends_moving_comes_to_rest_on_its_goal():
    t = np.linspace(0, 3.0, 600)
    x = np.c_[0.2 * np.sin(1.2 * t), 0.1 * t]  # still moving at the end: 0.17 and 0.1 m/s
    p = DmpParams(control_rate_hz=200)
    prim = Primitive.from_trajectory(t, x, p)
    r = prim.generate()
    i = int(round(t[-1] * 200))
    assert r.time[i] == pytest.approx(t[-1])
    assert np.linalg.norm(r.v[i]) > 0.1  # it follows the demo up to its end...
    assert np.linalg.norm(r.x[-1] - x[-1]) < 1e-4 and np.linalg.norm(r.v[-1]) < 1e-3  # ...then stops on g
    # the forcing term hands over continuously: no jump in acceleration at the demo's end
    jumps = np.linalg.norm(np.diff(r.a, axis=0), axis=1)
    assert jumps[i - 1: i + 1].max() < 5 * np.median(jumps[i - 20: i - 2]) + 1e-9
    short = Primitive.from_trajectory(t, x, DmpParams(control_rate_hz=200, settle=0.0)).generate()
    assert short.time[-1] == pytest.approx(t[-1]) and np.linalg.norm(short.x[-1] - x[-1]) < 2e-3


def test_five_times_faster_is_the_same_path_in_a_fifth_of_the_time():
    t, x = demo()
    prim = Primitive.from_trajectory(t, x, DmpParams(control_rate_hz=500))
    slow, fast = prim.generate(), prim.generate(tau=prim.tau / 5)
    assert fast.time[-1] == pytest.approx(slow.time[-1] / 5)
    np.testing.assert_allclose(interp(fast, slow.time / 5), slow.x, atol=2e-4)
    slower = prim.generate(tau=prim.tau * 2)  # and slower: twice the duration, the same path
    assert slower.time[-1] == pytest.approx(slow.time[-1] * 2)
    np.testing.assert_allclose(interp(slower, slow.time * 2), slow.x, atol=2e-4)
    assert np.abs(slower.v).max() == pytest.approx(np.abs(slow.v).max() / 2, rel=1e-3)


def test_goal_equal_to_start_does_not_explode():
    t, x = demo()
    prim = Primitive.from_trajectory(t, x, DmpParams())
    r = prim.generate(g=x[0])
    # the shape is kept (no collapse), nothing blows up, and it comes back near the goal
    assert np.all(np.isfinite(r.x)) and np.abs(r.x - x[0]).max() < 2 * np.abs(x - x[0]).max()
    assert np.ptp(r.x[:, 1]) > 0.5 * np.ptp(x[:, 1])
    assert np.linalg.norm(r.x[-1] - x[0]) < 0.05


def test_spatial_scale_scales_about_the_goal():
    t, x = demo()
    p = DmpParams()
    prim = Primitive.from_trajectory(t, x, p)
    base = prim.generate()
    r = scenario_rollout(prim, Scenario(name="s", expect="success", scale=2.0), ("x", "y"), "cartesian", p)
    np.testing.assert_allclose(r.x - prim.g, 2.0 * (base.x - prim.g), atol=1e-9)


def test_point_obstacle_on_the_path_is_passed_with_clearance():
    t, x = demo()
    p = DmpParams(clearance=0.02)
    prim = Primitive.from_trajectory(t, x, p)
    base = prim.generate()
    on_path = base.x[len(base.x) // 3]
    sc = Scenario(name="o", expect="success", obstacle={"kind": "point", "center": tuple(on_path), "radius": 0.0})
    r = scenario_rollout(prim, sc, ("x", "y"), "cartesian", p)
    d = np.linalg.norm(r.x - on_path, axis=1)
    assert np.min(np.linalg.norm(base.x - on_path, axis=1)) == 0.0  # without the term it goes through
    assert d.min() >= 0.02 and r.least_distance == pytest.approx(d.min(), abs=1e-3)
    assert np.linalg.norm(r.x[-1] - prim.g) < 0.02


def test_box_obstacle_is_kept_out():
    t, x = demo()
    p = DmpParams(clearance=0.01)
    prim = Primitive.from_trajectory(t, x, p)
    c = prim.generate().x[400]
    sc = Scenario(name="b", expect="success", obstacle={"kind": "box", "center": tuple(c), "size": (0.04, 0.04)})
    r = scenario_rollout(prim, sc, ("x", "y"), "cartesian", p)
    outside = np.maximum(np.abs(r.x - c) - 0.02, 0)
    assert np.linalg.norm(outside, axis=1).min() >= 0.01 - 1e-6


def test_scenario_with_wrong_goal_length_names_the_key():
    t, x = demo()
    prim = Primitive.from_trajectory(t, x, DmpParams())
    with pytest.raises(ConfigError, match=r"dataset key 'scenarios.g.goal': expected 2 values .* found 3"):
        scenario_rollout(prim, Scenario(name="g", expect="success", goal=(0, 0, 0)), ("x", "y"), "cartesian",
                         DmpParams())
    with pytest.raises(ConfigError, match="obstacles need a Cartesian dataset"):
        scenario_rollout(prim, Scenario(name="o", expect="success", obstacle={"kind": "point", "center": (0, 0)}),
                         ("j1", "j2"), "joint", DmpParams())


def test_a_rollout_that_leaves_the_joint_limits_is_a_warning(tmp_path, run_lfd):
    """Real Baxter greet recording: a goal 2 rad beyond s1's range is generated (the DMP goes where it is sent)
    and said, at the end of the run and in the recording's warnings panel."""
    from conftest import TEST_DATASETS, shared, write_dataset

    src = (TEST_DATASETS / "baxter_greet" / "dataset.toml").read_text()
    toml = src.replace('files = ["../../../../shared/data/baxter/birl/greet.dat"]',
                       f'files = ["{shared("baxter", "birl", "greet.dat")}"]')
    toml += ('\n[params.gmm_gmr]\nn_components = 5\n[[scenarios]]\nname = "far"\nexpect = "failure"\n'
             'offset = [0, 3.5, 0, 0, 0, 0, 0, 0]\n')
    folder = write_dataset(tmp_path / "greet", toml)
    code, _, err = run_lfd("run", folder, "--out", tmp_path / "out", "--only", "dmp")
    assert code == 0, err
    assert "rollout far: left_s1 leaves its position limits" in err
    import json

    m = json.loads((tmp_path / "out" / "baxter_greet" / "dmp" / "manifest.json").read_text())
    assert set(m["metrics"]["beyond_limits"]) == {"far"} and m["metrics"]["beyond_limits"]["far"]["excess_rad"] > 1
    from pipeline.recording import chunks

    assert "/stage_warnings" in chunks(tmp_path / "out" / "baxter_greet" / "dmp" / "dmp.rrd")

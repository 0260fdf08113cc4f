"""Structure-aware fuzzing of ``dataset.toml``: a valid dataset with one key set to a hostile value (another
type, NaN-like extremes, huge or tiny numbers, empty or long arrays). Every example must end as a user expects:
a result (exit 0 or 3) or a refusal naming ``dataset.toml`` and a line (exit 2); never a crash, never a half
entry. ``make test`` runs a few dozen examples (``FUZZ_EXAMPLES``), ``make fuzz`` thousands."""

from __future__ import annotations

import os
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from contract.errors import ConfigError, InputError
from pipeline.runner import OutputError, Runner
from stages.graph import PIPELINE

BASE = '''name = "fuzz"
robot = "kuka_iiwa"
space = "cartesian"
[source]
format = "lasa"
shape = "Line"
[plane]
origin = [0.55, 0.0, 0.20]
x_axis = [0.0, 1.0, 0.0]
scale = "fit"
[params.ingest]
trim_still = false
[params.dtw_align]
band = 0.2
[params.bic_select]
k_max = 3
[params.gmm_gmr]
n_components = 5
[params.dmp]
n_weights = 20
[params.playback]
pen_length = 0.1
[[scenarios]]
name = "s"
expect = "success"
time_scale = 1.5
goal = [0.0, 0.0]
'''

#: (table path, key) of BASE that a mutation may set.
KEYS = [((), "robot"), ((), "space"), (("source",), "shape"), (("plane",), "origin"), (("plane",), "x_axis"),
        (("plane",), "scale"), (("params", "ingest"), "trim_still"), (("params", "dtw_align"), "band"),
        (("params", "bic_select"), "k_max"), (("params", "gmm_gmr"), "n_components"),
        (("params", "dmp"), "n_weights"), (("params", "playback"), "pen_length"),
        (("scenarios", 0), "time_scale"), (("scenarios", 0), "goal"), (("scenarios", 0), "expect")]

HOSTILE = st.one_of(
    st.sampled_from([0, -1, 1, 2**31, 2**63 - 1, -(2**63), 0.0, -0.0, 1e-320, 1e308, -1e308, 5e-324,
                     True, False, "", "x", "0.1", "fit", "../..", "a" * 300, [], [0.0], [1e308, 1e308],
                     [0.0, 0.0, 0.0, 0.0, 0.0], ["a", "b"], {}, {"a": 1}]),
    st.floats(allow_nan=False, allow_infinity=False, width=64),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.lists(st.floats(allow_nan=False, allow_infinity=False, width=32), max_size=6),
)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"


def _mutate(path, key, value) -> str:
    """BASE with ``key`` of table ``path`` set to ``value``, as TOML text (line structure kept)."""
    lines = BASE.splitlines()
    header = {(): None, ("source",): "[source]", ("plane",): "[plane]", ("scenarios", 0): "[[scenarios]]"}
    head = header[path] if path in header else f"[{'.'.join(path)}]"
    start = 0 if head is None else lines.index(head) + 1
    end = next((i for i in range(start, len(lines)) if lines[i].startswith("[")), len(lines))
    for i in range(start, end):
        if lines[i].split("=")[0].strip() == key:
            lines[i] = f"{key} = {_toml_value(value)}"
            break
    text = "\n".join(lines) + "\n"
    tomllib.loads(text)  # the mutation keeps the file valid TOML: the schema, not the parser, must answer
    return text


@settings(max_examples=int(os.environ.get("FUZZ_EXAMPLES", "25")), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(k=st.integers(0, len(KEYS) - 1), value=HOSTILE)
def test_one_hostile_key_is_a_result_or_a_refusal_never_a_crash(tmp_path_factory, k, value):
    path, key = KEYS[k]
    folder = tmp_path_factory.mktemp("fuzz")
    (folder / "dataset.toml").write_text(_mutate(path, key, value))
    out = tmp_path_factory.getbasetemp() / "fuzz_out"  # shared: upstream stages of equal keys are cached
    try:
        r = Runner(PIPELINE, folder, out)
        r.run()
    except (ConfigError, InputError) as e:
        assert "dataset.toml" in str(e) or folder.name in str(e), str(e)
    except OutputError as e:  # pragma: no cover - the disk, not the input
        pytest.skip(str(e))
    for p in (out.iterdir() if out.exists() else ()):
        for q in (p.iterdir() if p.is_dir() else ()):
            assert ".tmp-" not in q.name, f"half entry left: {q}"

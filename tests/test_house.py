"""The house rules: kernels and stages never load the runner (or rerun, pybullet), cache keys follow the
code's real imports, the wiring is checked before any work, and the stage that judges scenarios is declared."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from contract.errors import ConfigError
from pipeline.graph import PipelineSpec, StageSpec, forget_code
from pipeline.runner import Runner

ROOT = Path(__file__).resolve().parents[1]
KERNELS = sorted(f"kernels.{p.stem}" for p in (ROOT / "kernels").glob("*.py") if p.stem != "__init__")
STAGE_FUNCS = sorted({s.func.partition(":")[0] for s in __import__("stages.graph").graph.PIPELINE.stages})


def _loaded_after_import(modules: list[str]) -> set[str]:
    code = ("import sys, json\n" + "".join(f"import {m}\n" for m in modules)
            + "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    return set(json.loads(out.stdout))


def test_kernels_load_no_runner_pydantic_rerun_or_pybullet():
    loaded = _loaded_after_import(["contract", "contract.errors", "contract.sources", "contract.context", *KERNELS])
    assert not loaded & {"pipeline", "stages", "pydantic", "rerun", "pybullet", "sklearn"}, loaded
    assert len(KERNELS) >= 6


@pytest.mark.parametrize("module", STAGE_FUNCS)
def test_stages_load_no_runner_rerun_or_pybullet(module):
    loaded = _loaded_after_import([module])
    assert not loaded & {"pipeline", "rerun", "pybullet"}, loaded


def test_real_graph_closures():
    from pipeline.runner import stage_code
    from stages.graph import PIPELINE

    code = {s.name: stage_code(PIPELINE, s) for s in PIPELINE.stages}
    assert "example-robot-data" in code["ingest"].distributions  # reads Baxter's URDF (stages.robots)
    assert "scikit-learn" in code["gmm_gmr"].distributions and "scikit-learn" not in code["bic_select"].distributions
    assert {"kernels.dtw", "stages.viewkit", "stages.dtw_align.view"} <= set(code["dtw_align"].modules)
    assert "kernels.em_compiled" in code["bic_select"].modules  # imported inside a function
    for c in code.values():
        assert "stages.schema" not in c.modules and not any(m.startswith("pipeline") for m in c.modules)


# -- a small project of its own, so that tests can edit its files --------------------------------------

FILES = {
    "__init__.py": "",
    "schema.py": '''
        from pydantic import BaseModel, ConfigDict

        class _M(BaseModel):
            model_config = ConfigDict(extra="forbid", frozen=True)

        class AParams(_M):
            offset: float = 0.0

        class BParams(_M):
            factor: float = 2.0

        class Scenario(_M):
            name: str
            expect: str = "success"

        class Params(_M):
            a: AParams = AParams()
            b: BParams = BParams()

        class Config(_M):
            name: str | None = None
            label: str = "x"
            params: Params = Params()
            scenarios: tuple[Scenario, ...] = ()

            def input_files(self):
                return ("*.txt",), False, "files"
        ''',
    "types.py": '''
        from dataclasses import dataclass
        import numpy as np

        @dataclass(frozen=True)
        class Vec:
            v: np.ndarray

            def to_store(self):
                return {"v": self.v}, {}

            @classmethod
            def from_store(cls, arrays, meta):
                return cls(arrays["v"])

        @dataclass(frozen=True)
        class Judged:
            met: tuple

            def to_store(self):
                return {}, {"met": list(self.met)}

            @classmethod
            def from_store(cls, arrays, meta):
                return cls(tuple(meta["met"]))

            def verdicts(self):
                return [{"scenario": n, "met": m, "outcome": "judged"} for n, m in self.met]
        ''',
    "steps.py": '''
        import numpy as np
        from tproj.types import Judged, Vec

        def stage_a(files, *, params, ctx, label):
            return {"va": Vec(np.array([float(x) for f in files.files for x in f.data.split()]) + params.offset)}, {}

        def stage_b(va, *, params, ctx, scenarios):
            met = tuple((s.name, bool(va.v.sum() * params.factor > 0) == (s.expect == "success")) for s in scenarios)
            return {"vb": Vec(va.v * params.factor), "judged": Judged(met)}, {"warnings": ["b looked twice"]}
        ''',
    "colours.py": "RED = (255, 0, 0)\n",
    "view_a.py": '''
        def record(rec, *, outputs, inputs, params, label):
            return None
        ''',
    "view_b.py": '''
        from tproj.colours import RED

        def record(rec, *, outputs, inputs, params, scenarios):
            import rerun as rr
            rec.log("/b", rr.Points3D([[0, 0, 0]], colors=[RED]), static=True)
            return None
        ''',
}


def _stages(config_a=("label",), b_func="tproj.steps:stage_b"):
    return (
        StageSpec("a", 1, "tproj.steps:stage_a", ("files",), {"va": "tproj.types:Vec"}, config=config_a,
                  record="tproj.view_a:record"),
        StageSpec("b", 1, b_func, ("va",), {"vb": "tproj.types:Vec", "judged": "tproj.types:Judged"},
                  config=("scenarios",), record="tproj.view_b:record", verdicts="judged"),
    )


def _spec(**kw):
    return PipelineSpec("lfd-test", "tproj.schema:Config", ("files",), _stages(**kw), packages=("tproj",),
                        scenarios="scenarios")


@pytest.fixture
def proj(tmp_path, monkeypatch):
    pkg = tmp_path / "src" / "tproj"
    pkg.mkdir(parents=True)
    for name, text in FILES.items():
        (pkg / name).write_text(textwrap.dedent(text).lstrip())
    monkeypatch.syspath_prepend(str(tmp_path / "src"))
    for m in [m for m in sys.modules if m == "tproj" or m.startswith("tproj.")]:
        del sys.modules[m]
    forget_code()
    ds = tmp_path / "ds"
    ds.mkdir()
    (ds / "n.txt").write_text("1 2 3\n")
    (ds / "dataset.toml").write_text('label = "x"\n[[scenarios]]\nname = "up"\n')
    yield pkg, ds, tmp_path / "out"
    for m in [m for m in sys.modules if m == "tproj" or m.startswith("tproj.")]:
        del sys.modules[m]


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    forget_code()  # as a new `lfd` process would see it
    for m in [m for m in sys.modules if m == "tproj" or m.startswith("tproj.")]:
        del sys.modules[m]


def _status(ds, out, spec=None):
    return {s.spec.name: (s.status, s.reason) for s in Runner(spec or _spec(), ds, out).status()}


def test_editing_a_helper_of_one_view_makes_exactly_that_stage_stale(proj):
    pkg, ds, out = proj
    forget_code()
    Runner(_spec(), ds, out).run()
    assert _status(ds, out) == {"a": ("cached", ""), "b": ("cached", "")}
    _edit(pkg / "colours.py", "(255, 0, 0)", "(250, 0, 0)")
    st = _status(ds, out)
    assert st["a"] == ("cached", "")
    assert st["b"] == ("stale", "code changed: tproj.colours edited")
    states = {s.spec.name: s.status for s in Runner(_spec(), ds, out).run()}
    assert states == {"a": "cached", "b": "ran"}


def test_schema_edits_rerun_only_the_stages_whose_values_change(proj):
    pkg, ds, out = proj
    forget_code()
    Runner(_spec(), ds, out).run()
    _edit(pkg / "schema.py", "class Scenario(_M):", "class Scenario(_M):\n    \"\"\"A scenario.\"\"\"\n")
    assert _status(ds, out) == {"a": ("cached", ""), "b": ("cached", "")}
    _edit(pkg / "schema.py", "factor: float = 2.0", "factor: float = 3.0")
    assert _status(ds, out) == {"a": ("cached", ""), "b": ("stale", "parameter changed: params.b.factor")}


def test_a_new_import_is_named(proj):
    pkg, ds, out = proj
    forget_code()
    Runner(_spec(), ds, out).run()
    _edit(pkg / "view_a.py", "def record(", "from tproj.colours import RED\n\n\ndef record(")
    assert _status(ds, out)["a"] == ("stale", "code changed: tproj.view_a edited, tproj.colours now imported")


def test_report_takes_verdicts_from_the_declared_stage(proj):
    pkg, ds, out = proj
    forget_code()
    r = Runner(_spec(), ds, out)
    r.run()
    assert r.report["scenarios"][0]["verdict"]["met"] is True and r.report["all_met"] is True
    assert r.report["warnings"] == [{"stage": "b", "warning": "b looked twice"}]
    (ds / "dataset.toml").write_text('label = "x"\n[[scenarios]]\nname = "up"\nexpect = "failure"\n')
    r = Runner(_spec(), ds, out)
    r.run()
    assert r.report["all_met"] is False
    r = Runner(_spec(), ds, out)
    r.run(only="a")
    assert r.report["all_met"] is False and r.report["unjudged"] == 1
    assert "did not run" in r.report["scenarios"][0]["verdict"]["outcome"]
    rep = json.loads((out / "ds" / "report.json").read_text())
    assert rep["stages"][0]["status"] == "cached" and rep["stages"][0]["computed_seconds"] > 0


@pytest.mark.parametrize("kw,match", [
    (dict(config_a=("lable",)), r"stage 'a' reads dataset key\(s\) \['lable'\], which tproj.schema:Config does not"),
    (dict(config_a=()), r"stage 'a': tproj.steps:stage_a needs \['label'\], which the graph does not give"),
    (dict(config_a=("label", "name")),
     r"stage 'a': tproj.steps:stage_a is called with \['name'\], which it does not take"),
    (dict(b_func="tproj.steps:stage_bb"), r"module 'tproj.steps' \(.*steps.py\) defines no function 'stage_bb'"),
])
def test_wiring_is_checked_before_any_work(proj, kw, match):
    pkg, ds, out = proj
    with pytest.raises(ConfigError, match=match):
        Runner(_spec(**kw), ds, out)
    assert not out.exists()


def test_a_judge_that_is_not_an_output_is_refused(proj):
    pkg, ds, out = proj
    a, b = _stages()
    bad = PipelineSpec("t", "tproj.schema:Config", ("files",), (a, StageSpec(**{**b.__dict__, "verdicts": "vc"})),
                       packages=("tproj",), scenarios="scenarios")
    with pytest.raises(ConfigError, match="judges scenarios with 'vc', which is not one of its outputs"):
        Runner(bad, ds, out)


def test_the_import_scan_finds_every_form():
    from pipeline.graph import _imports

    text = textwrap.dedent('''
        """Docs."""
        from __future__ import annotations
        import numpy as np, rerun.blueprint as rrb
        from . import sibling
        from .. import cousin
        from .sub.deep import (
            alpha,
            beta as b,
        )
        from kernels import dtw  # a submodule
        __distributions__ = ("example-robot-data",)

        def lazy():
            import pybullet
            from stages.types import Demo
        ''')
    names, dists = _imports(text, "stages.pkg.mod", False)
    assert {"numpy", "rerun.blueprint", "stages.pkg", "stages.pkg.sibling", "stages", "stages.cousin",
            "stages.pkg.sub.deep", "stages.pkg.sub.deep.alpha", "stages.pkg.sub.deep.beta", "kernels",
            "kernels.dtw", "pybullet", "stages.types", "stages.types.Demo"} <= names
    assert "__future__" not in names and dists == {"example-robot-data"}
    names, _ = _imports("from . import x\n", "stages.pkg", True)  # in a package's __init__
    assert names == {"stages.pkg", "stages.pkg.x"}

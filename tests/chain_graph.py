"""A three-stage chain (a -> b -> c) for testing the runner's cache rules in isolation from the science.

Stage a parses numbers from the raw files, b scales them, c sums them; each counts its calls so tests
can see what was recomputed."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from contract.errors import InputError
from pipeline.graph import PipelineSpec, StageSpec

CALLS: dict[str, int] = {"a": 0, "b": 0, "c": 0}
FAIL_IN: set[str] = set()


class _M(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class AParams(_M):
    offset: float = 0.0


class BParams(_M):
    factor: float = Field(2.0, gt=0)


class CParams(_M):
    power: int = Field(1, ge=1)


class Params(_M):
    a: AParams = AParams()
    b: BParams = BParams()
    c: CParams = CParams()


class Config(_M):
    name: str | None = None
    files: tuple[str, ...] = ("*.txt",)
    label: str = "x"
    params: Params = Params()

    def input_files(self):
        return self.files, False, "files"


@dataclass(frozen=True)
class Vec:
    v: np.ndarray

    def to_store(self):
        return {"v": self.v}, {}

    @classmethod
    def from_store(cls, arrays, meta):
        return cls(arrays["v"])


def stage_a(files, *, params, ctx, label):
    CALLS["a"] += 1
    if "a" in FAIL_IN:
        raise KeyboardInterrupt
    vals = []
    for f in files.files:
        for i, line in enumerate(f.data.decode().split(), 1):
            try:
                vals.append(float(line) + params.offset)
            except ValueError:
                raise InputError(f"{f.display}, line {i}: expected a number, found {line!r}") from None
    return {"va": Vec(np.array(vals))}, {"summary": {"n": len(vals)}, "label": label}


def stage_b(va, *, params, ctx):
    CALLS["b"] += 1
    if "b" in FAIL_IN:
        raise RuntimeError("boom")
    return {"vb": Vec(va.v * params.factor)}, {}


def stage_c(vb, *, params, ctx):
    CALLS["c"] += 1
    return {"vc": Vec(np.array([np.sum(vb.v ** params.power)]))}, {}


def stages(version_b: int = 1):
    return (
        StageSpec("a", 1, "chain_graph:stage_a", ("files",), {"va": "chain_graph:Vec"}, config=("label",)),
        StageSpec("b", version_b, "chain_graph:stage_b", ("va",), {"vb": "chain_graph:Vec"}),
        StageSpec("c", 1, "chain_graph:stage_c", ("vb",), {"vc": "chain_graph:Vec"}),
    )


PIPELINE = PipelineSpec(app_id="lfd-test", config_model="chain_graph:Config", external=("files",),
                        stages=stages(), packages=("chain_graph",))

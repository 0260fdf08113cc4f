"""The stage graph: specs that name what each stage computes, and the checks made before any work.

A spec names its function, recorder, artifact types and parameter model by import path ("module:attr"),
so declaring the graph imports nothing heavy and ``lfd --help`` stays fast. The checks read the stage
modules' source (``ast``) rather than importing them, so ``lfd status`` does not load numpy or rerun.

The code part of a stage's cache key is derived, not declared: the transitive closure of the project
modules its function and its recorder import (every ``import`` statement, also those inside functions;
a package's ``__init__`` for each of its modules), each module's sha256, and the versions of the installed
distributions those modules import. A module that reads a distribution's data files without importing it
(a URDF shipped in a package) names the distribution in a module-level ``__distributions__`` tuple.
"""

from __future__ import annotations

import ast
import hashlib
import importlib
import importlib.util
import re
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

from contract.errors import ConfigError


@dataclass(frozen=True)
class StageSpec:
    """One stage.

    Attributes
    ----------
    name : the stage's name; also the ``[params.<name>]`` section of ``dataset.toml`` and its folder.
    version : bump when the stage's outputs change meaning (explicit, beside the code hash).
    func : "module:function"; called as ``func(**inputs, params=..., ctx=..., **config_parts)`` and
        returning ``(outputs: dict[name, artifact], metrics: dict)``.
    inputs : artifact names, each produced upstream or external (provided by the runner).
    outputs : artifact name -> "module:Class" of its type.
    config : dataset-level keys the stage reads; their values enter its cache key.
    record : "module:function" writing the stage's Rerun recording, or None; called as
        ``record(rec, outputs=..., inputs=..., params=..., **config_parts)``.
    verdicts : the output artifact whose ``verdicts()`` judges the pipeline's scenarios (one stage at
        most), or None.
    """

    name: str
    version: int
    func: str
    inputs: tuple[str, ...]
    outputs: Mapping[str, str]
    description: str = ""
    config: tuple[str, ...] = ()
    record: str | None = None
    verdicts: str | None = None


@dataclass(frozen=True)
class PipelineSpec:
    """The whole graph: an application id for recordings, the dataset schema, external artifacts, the
    stages in order, the project's own top-level packages (whose modules enter code hashes) and the
    dataset key that lists the scenarios a stage judges."""

    app_id: str
    config_model: str
    external: tuple[str, ...]
    stages: tuple[StageSpec, ...]
    packages: tuple[str, ...] = ()
    scenarios: str | None = None

    def stage(self, name: str) -> StageSpec:
        for s in self.stages:
            if s.name == name:
                return s
        raise ConfigError(f"unknown stage '{name}' (stages: {', '.join(s.name for s in self.stages)})")

    def upstream(self, name: str) -> tuple[StageSpec, ...]:
        """The stages up to and including ``name``, in order."""
        names = [s.name for s in self.stages]
        if name not in names:
            raise ConfigError(f"unknown stage '{name}' (stages: {', '.join(names)})")
        return self.stages[: names.index(name) + 1]

    def check(self) -> None:
        """Every input produced upstream (or external), every output produced once, names unique, at most
        one stage judging scenarios (and only where the dataset has them)."""
        available = set(self.external)
        seen: set[str] = set()
        judges = []
        for s in self.stages:
            if s.name in seen:
                raise ConfigError(f"stage graph: stage '{s.name}' is declared twice")
            seen.add(s.name)
            missing = [i for i in s.inputs if i not in available]
            if missing:
                raise ConfigError(f"stage graph: stage '{s.name}' needs {missing}, which no earlier stage "
                                  f"produces (available: {sorted(available)})")
            dup = [o for o in s.outputs if o in available]
            if dup:
                raise ConfigError(f"stage graph: stage '{s.name}' produces {dup} again")
            available.update(s.outputs)
            if s.verdicts is not None:
                if s.verdicts not in s.outputs:
                    raise ConfigError(f"stage graph: stage '{s.name}' judges scenarios with '{s.verdicts}', "
                                      f"which is not one of its outputs {sorted(s.outputs)}")
                judges.append(s.name)
        if len(judges) > 1:
            raise ConfigError(f"stage graph: stages {judges} all judge scenarios; one may")
        if judges and self.scenarios is None:
            raise ConfigError(f"stage graph: stage '{judges[0]}' judges scenarios, but the graph names no "
                              f"dataset key that lists them (PipelineSpec.scenarios)")

    def check_wiring(self, config_model: Any) -> None:
        """Every name a stage is called with is a parameter of its function (and of its recorder), every
        parameter without a default is given, and every dataset-level key it reads is a field of the
        dataset schema; every stage has a parameter section and every section is a stage. Read from the
        source, nothing imported: a misspelt name is an error before any stage runs."""
        fields = set(config_model.model_fields)
        sections = set(config_model.model_fields["params"].annotation.model_fields)
        names = {s.name for s in self.stages}
        if sections != names:
            raise ConfigError(f"stage graph: parameter sections {sorted(sections)} do not match the stages "
                              f"{sorted(names)}")
        if self.scenarios is not None and self.scenarios not in fields:
            raise ConfigError(f"stage graph: the scenarios key '{self.scenarios}' is not a field of "
                              f"{self.config_model} (fields: {sorted(fields)})")
        for s in self.stages:
            unknown = [k for k in s.config if k not in fields]
            if unknown:
                raise ConfigError(f"stage graph: stage '{s.name}' reads dataset key(s) {unknown}, which "
                                  f"{self.config_model} does not have (fields: {sorted(fields)})")
            given = {"func": set(s.inputs) | {"params", "ctx"} | set(s.config),
                     "record": {"rec", "outputs", "inputs", "params"} | set(s.config)}
            for role in ("func", "record"):
                path = getattr(s, role)
                if path is None:
                    continue
                sig = signature(path)
                extra = sorted(given[role] - sig.accepted) if not sig.var_keyword else []
                lacking = sorted(sig.required - given[role])
                if extra or lacking:
                    what = []
                    if extra:
                        what.append(f"is called with {extra}, which it does not take")
                    if lacking:
                        what.append(f"needs {lacking}, which the graph does not give")
                    raise ConfigError(f"stage graph: stage '{s.name}': {path} {' and '.join(what)} "
                                      f"(its parameters: {sorted(sig.accepted)})")


@dataclass(frozen=True)
class Signature:
    accepted: frozenset[str]
    required: frozenset[str]
    var_keyword: bool


@lru_cache(maxsize=None)
def signature(path: str) -> Signature:
    """The parameters of the function at "module:function", read from its source."""
    module, _, attr = path.partition(":")
    file = module_file(module)
    if file is None:
        raise ConfigError(f"stage graph: cannot find module '{module}' (named by '{path}')")
    tree = ast.parse(file.read_bytes(), str(file))
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name == attr:
            a = node.args
            pos = a.posonlyargs + a.args
            required = [p.arg for p in pos[: len(pos) - len(a.defaults)]]
            required += [p.arg for p, d in zip(a.kwonlyargs, a.kw_defaults) if d is None]
            accepted = [p.arg for p in pos + a.kwonlyargs]
            return Signature(frozenset(accepted), frozenset(required), a.kwarg is not None)
    raise ConfigError(f"stage graph: module '{module}' ({file}) defines no function '{attr}' (named by '{path}')")


def import_object(path: str) -> Any:
    module, _, attr = path.partition(":")
    obj = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


# -- code closure ---------------------------------------------------------------------------------------

@lru_cache(maxsize=None)
def _top_location(top: str) -> tuple[Path | None, bool]:
    """(file or package folder, is_package) of a top-level module, without importing it."""
    spec = importlib.util.find_spec(top)
    if spec is None:
        return None, False
    if spec.submodule_search_locations:
        return Path(list(spec.submodule_search_locations)[0]), True
    return (Path(spec.origin), False) if spec.origin else (None, False)


def module_file(module: str) -> Path | None:
    """The source file of ``module`` (a package's ``__init__.py``), found on disk; None if there is none."""
    top, *rest = module.split(".")
    loc, is_pkg = _top_location(top)
    if loc is None:
        return None
    if not rest:
        if not is_pkg:
            return loc
        return loc / "__init__.py" if (loc / "__init__.py").is_file() else None
    if not is_pkg:
        return None
    base = loc.joinpath(*rest)
    for cand in (base.with_suffix(".py"), base / "__init__.py"):
        if cand.is_file():
            return cand
    return None


@dataclass(frozen=True)
class CodeClosure:
    """What a stage's results depend on in code: project module -> sha256 of its source, and the
    installed distributions those modules import (or declare in ``__distributions__``)."""

    modules: Mapping[str, str]
    distributions: tuple[str, ...]

    @property
    def digest(self) -> str:
        h = hashlib.sha256()
        for mod in sorted(self.modules):
            h.update(f"{mod}\0{self.modules[mod]}\0".encode())
        return h.hexdigest()


_FROM = re.compile(r"^[ \t]*from[ \t]+(\.*[\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n#;]+)", re.M)
_IMPORT = re.compile(r"^[ \t]*import[ \t]+([^\n#;]+)", re.M)
_DECLARED = re.compile(r"^__distributions__[ \t]*=[ \t]*(\([^)]*\)|\[[^\]]*\])", re.M)


def _imports(text: str, module: str, is_pkg: bool) -> tuple[set[str], set[str]]:
    """(absolute module names imported anywhere in ``text``, also inside functions; distributions named in
    a module-level ``__distributions__``). A line scan, not a parse (ten times faster, and a cached
    ``lfd run`` reads every module): an import statement quoted at the start of a docstring line counts
    too, which can only add to a closure, never drop from it."""
    names, dists = set(), set()
    package = module if is_pkg else module.rpartition(".")[0]
    for m in _IMPORT.finditer(text):
        names.update(p.split(" as ")[0].strip() for p in m.group(1).split(","))
    for m in _FROM.finditer(text):
        base = m.group(1)
        if base.startswith("."):
            level = len(base) - len(base.lstrip("."))
            parts = package.split(".")
            rest = base.lstrip(".")
            base = ".".join(parts[: len(parts) - level + 1] + ([rest] if rest else []))
        if base == "__future__":
            continue
        names.add(base)
        for p in m.group(2).strip("()").replace("\\", " ").split(","):
            p = p.split(" as ")[0].strip()
            if p and p != "*":
                names.add(f"{base}.{p}")
    for m in _DECLARED.finditer(text):
        dists.update(ast.literal_eval(m.group(1)))
    return {n for n in names if n and all(part.isidentifier() for part in n.split("."))}, dists


@lru_cache(maxsize=1)
def _distributions_of_modules() -> Mapping[str, list[str]]:
    """Top-level module -> installed distributions providing it.

    ``importlib.metadata.packages_distributions()`` reads every installed distribution's file list (0.15 s
    here, more than a whole cached ``lfd run`` should take), so its answer is kept in the user's cache
    folder under a fingerprint of what is installed: the names of the ``.dist-info`` folders (name and
    version) on ``sys.path``. Installing, upgrading or removing a package changes the fingerprint."""
    import json
    import os
    from importlib.metadata import packages_distributions

    infos = []
    for p in sys.path:
        try:
            infos += [f"{p}/{n}" for n in os.listdir(p or ".") if n.endswith((".dist-info", ".egg-info"))]
        except OSError:
            continue
    key = hashlib.sha256("\n".join(sorted(infos)).encode()).hexdigest()[:32]
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "lfd-pipeline"
    cache = base / f"distributions-{key}.json"
    try:
        return json.loads(cache.read_text())
    except (OSError, ValueError):
        pass
    found = {k: list(v) for k, v in packages_distributions().items()}
    try:
        base.mkdir(parents=True, exist_ok=True)
        tmp = cache.with_name(f".{cache.name}.{os.getpid()}")
        tmp.write_text(json.dumps(found))
        os.replace(tmp, cache)
    except OSError:  # a read-only home: compute it every time
        pass
    return found


@lru_cache(maxsize=None)
def _scan(file: Path, mtime_ns: int, size: int, module: str) -> tuple[str, frozenset[str], frozenset[str]]:
    """(sha256, imported module names, declared distributions) of one source file, once per process."""
    data = file.read_bytes()
    names, declared = _imports(data.decode("utf-8", "replace"), module, file.name == "__init__.py")
    return hashlib.sha256(data).hexdigest(), frozenset(names), frozenset(declared)


@lru_cache(maxsize=None)
def code_closure(roots: tuple[str, ...], packages: tuple[str, ...], exclude: tuple[str, ...] = ()) -> CodeClosure:
    """The project modules reachable by imports from ``roots`` (top-level packages ``packages``), minus
    ``exclude`` (modules whose effect enters the key another way, such as the dataset schema, whose
    validated values are hashed), and the distributions they import."""
    dist_of = _distributions_of_modules()
    stdlib = sys.stdlib_module_names
    modules: dict[str, str] = {}
    dists: set[str] = set()
    queue = list(roots)
    while queue:
        mod = queue.pop()
        if mod in modules or mod in exclude:
            continue
        top = mod.split(".")[0]
        if top not in packages:
            if top not in stdlib and top in dist_of:
                dists.update(dist_of[top])
            continue
        file = module_file(mod)
        if file is None:  # "from pkg import name" where name is not a module
            continue
        st = file.stat()
        modules[mod], names, declared = _scan(file, st.st_mtime_ns, st.st_size, mod)
        parts = mod.split(".")
        queue += [".".join(parts[:i]) for i in range(1, len(parts))]  # importing a.b.c runs a and a.b
        queue += sorted(names)
        dists |= declared
    return CodeClosure(modules=dict(sorted(modules.items())), distributions=tuple(sorted(dists)))


def forget_code() -> None:
    """Drop the cached closures and module locations (for a process that edits or moves the code)."""
    code_closure.cache_clear()
    _scan.cache_clear()
    _top_location.cache_clear()
    signature.cache_clear()


@lru_cache(maxsize=None)
def library_versions(names: tuple[str, ...]) -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for n in names:
        try:
            out[n] = version(n)
        except PackageNotFoundError:
            out[n] = "absent"
    return out

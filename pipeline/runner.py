"""Running the graph: plan, cache keys, staleness, atomic stage folders, recordings and the report.

Cache key of a stage = sha256 of canonical JSON of: stage name, explicit version, hash of its code (the
project modules its function and recorder import, transitively: ``pipeline.graph.code_closure``), the
versions of the distributions that code imports, its parameters, the dataset-level values it reads, and
the content hash of every input artifact. A stage is *cached* when its folder holds a manifest with that key and
every file the manifest lists still has its recorded sha256; otherwise it is *stale* (with the reason)
or *missing*. Stage folders are written under a temporary name and renamed into place, manifest last,
so an interrupted or failed stage leaves no half entry.
"""

from __future__ import annotations

import json
import os
import shutil
import time
import traceback
import uuid
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Iterable

from contract.errors import ConfigError, InputError
from contract.sources import SourceFile, SourceFiles
from pipeline.artifacts import content_hash, load_artifact, save_artifact
from pipeline.config import load_toml, locate_key, resolve_files, validate
from pipeline.graph import PipelineSpec, StageSpec, code_closure, import_object, library_versions
from pipeline.hashing import hash_file, hash_json

MANIFEST = "manifest.json"


@dataclass
class Dataset:
    """A loaded, validated dataset folder."""

    folder: Path
    toml_path: Path
    config: Any
    name: str


@dataclass
class RunContext:
    """What the runner lends a stage besides its data (``contract.context.StageContext``): the threads it
    may use and a progress reporter."""

    jobs: int = 1
    progress: Callable[[Iterable, str, int | None], Iterable] = lambda it, desc="", total=None: it

    def track(self, iterable: Iterable, description: str = "", total: int | None = None) -> Iterable:
        return self.progress(iterable, description, total)


@dataclass
class ArtifactRef:
    """An artifact known by its content hash, loaded from its stage folder only when needed."""

    name: str
    type_path: str
    hash: str
    folder: Path | None = None
    value: Any = None

    def get(self):
        if self.value is None:
            self.value = load_artifact(import_object(self.type_path), self.folder, self.name)
        return self.value


@dataclass
class StageState:
    spec: StageSpec
    key: str | None
    status: str  # cached | stale | missing | ran | blocked
    reason: str = ""
    manifest: dict | None = None
    seconds: float = 0.0
    key_parts: dict = field(default_factory=dict)


def load_dataset(pipeline: PipelineSpec, folder: Path) -> Dataset:
    """Read and validate ``folder/dataset.toml`` completely (every stage's parameters) before any work."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ConfigError(f"{folder}: no such dataset folder")
    path = folder / "dataset.toml"
    data, text = load_toml(path)
    model = import_object(pipeline.config_model)
    pipeline.check()
    pipeline.check_wiring(model)
    config = validate(model, data, text, path)
    return Dataset(folder=folder, toml_path=path, config=config, name=config.name or folder.resolve().name)


def read_sources(ds: Dataset) -> SourceFiles:
    patterns, allow_outside, key = ds.config.input_files()
    line = locate_key(ds.toml_path.read_text(), key.split("."))
    where = f"{ds.toml_path}:{line}: key '{key}'" if line else f"{ds.toml_path}: key '{key}'"
    files = resolve_files(ds.folder, patterns, allow_outside, where)
    out = []
    for f in files:
        rel = os.path.relpath(f, ds.folder)
        # Messages show the path as the user can type it: relative when under the working folder.
        cwd = Path.cwd()
        display = str(f.resolve().relative_to(cwd)) if f.resolve().is_relative_to(cwd) else str(f.resolve())
        out.append(SourceFile(name=Path(rel).as_posix(), display=display, data=f.read_bytes()))
    return SourceFiles(tuple(out))


def _params(ds: Dataset, spec: StageSpec):
    return getattr(ds.config.params, spec.name)


def _config_parts(ds: Dataset, spec: StageSpec) -> dict[str, Any]:
    return {k: getattr(ds.config, k) for k in spec.config}


def _jsonable(obj: Any) -> Any:
    if hasattr(obj, "model_dump"):
        return obj.model_dump(mode="json")
    if isinstance(obj, (list, tuple)):
        return [_jsonable(o) for o in obj]
    return obj


def stage_code(pipeline: PipelineSpec, spec: StageSpec):
    """The code closure of a stage: its function's and its recorder's modules and all they import."""
    roots = tuple(p.partition(":")[0] for p in (spec.func, spec.record) if p)
    schema = pipeline.config_model.partition(":")[0]  # hashed through the values it validates
    return code_closure(roots, pipeline.packages, (schema,) if schema not in roots else ())


def stage_key(pipeline: PipelineSpec, spec: StageSpec, ds: Dataset, input_hashes: dict[str, str]) -> tuple[str, dict]:
    code = stage_code(pipeline, spec)
    parts = {
        "stage": spec.name,
        "version": spec.version,
        "code": code.digest,
        "code_modules": dict(code.modules),
        "libraries": library_versions(code.distributions),
        "params": _jsonable(_params(ds, spec)),
        "config": {k: _jsonable(v) for k, v in _config_parts(ds, spec).items()},
        "inputs": dict(sorted(input_hashes.items())),
    }
    key = hash_json({k: v for k, v in parts.items() if k != "code_modules"})  # the digest covers them
    return key, parts


def _read_manifest(folder: Path) -> dict | None:
    """The stage folder's manifest; None when there is none; ``{}`` when it cannot be a cache entry
    (unreadable, not an object, or without its key, outputs and files)."""
    path = folder / MANIFEST
    if not path.exists():
        return None
    try:
        m = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    ok = (isinstance(m, dict) and isinstance(m.get("key"), str) and isinstance(m.get("files"), dict)
          and isinstance(m.get("outputs"), dict)
          and all(isinstance(o, dict) and isinstance(o.get("content_hash"), str) for o in m["outputs"].values()))
    return m if ok else {}


def _files_intact(folder: Path, manifest: dict) -> str:
    """'' when every file the manifest lists has its recorded sha256, else the reason."""
    for name, digest in manifest.get("files", {}).items():
        p = folder / name
        if not p.is_file():
            return f"output file {name} is missing"
        if hash_file(p) != digest:
            return f"output file {name} changed on disk"
    return ""


def _why_stale(old: dict, parts: dict) -> str:
    reasons = []
    if old.get("version") != parts["version"]:
        reasons.append(f"stage version {old.get('version')} -> {parts['version']}")
    if old.get("code_hash") != parts["code"]:
        o, n = old.get("code_modules") or {}, parts["code_modules"]
        edited = sorted(m for m in set(o) & set(n) if o[m] != n[m])
        added, gone = sorted(set(n) - set(o)), sorted(set(o) - set(n))
        what = ([f"{m} edited" for m in edited] + [f"{m} now imported" for m in added]
                + [f"{m} no longer imported" for m in gone])
        reasons.append(f"code changed: {', '.join(what)}" if what else "code changed")
    if old.get("libraries") != parts["libraries"]:
        o, n = old.get("libraries") or {}, parts["libraries"]
        changed = [f"{k} {o.get(k, 'absent')} -> {n.get(k, 'absent')}" for k in sorted(set(o) | set(n))
                   if o.get(k) != n.get(k)]
        reasons.append(f"library versions changed ({', '.join(changed)})")
    for section in ("params", "config"):
        o, n = old.get(section) or {}, parts[section]
        if o != n:
            keys = sorted(k for k in set(o) | set(n) if o.get(k) != n.get(k))
            if section == "params":
                keys = [f"params.{parts['stage']}.{k}" for k in keys]
            reasons.append(f"{'parameter' if section == 'params' else 'dataset key'} changed: {', '.join(keys)}")
    o = old.get("inputs") or {}
    changed = sorted(k for k in set(o) | set(parts["inputs"]) if o.get(k) != parts["inputs"].get(k))
    if changed:
        reasons.append(f"input changed: {', '.join(changed)}")
    return "; ".join(reasons) or "cache key changed"


def default_jobs() -> int:
    """The threads a stage may use when nobody says: the cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


class Runner:
    """Plans and runs the stages of ``pipeline`` on one dataset folder. ``jobs``: the threads a stage may
    use (``lfd run --jobs``; default the cores this process may run on)."""

    def __init__(self, pipeline: PipelineSpec, dataset_dir: Path, out_root: Path, *, jobs: int | None = None,
                 console=None):
        self.pipeline = pipeline
        self.ds = load_dataset(pipeline, dataset_dir)
        self.out_dir = Path(out_root) / self.ds.name
        self.jobs = jobs or default_jobs()
        self.console = console
        self._refs: dict[str, ArtifactRef] | None = None

    @property
    def refs(self) -> dict[str, ArtifactRef]:
        """Artifacts known so far; the raw files are read on first use (``lfd view`` never reads them)."""
        if self._refs is None:
            sources = read_sources(self.ds)
            self._refs = {"files": ArtifactRef("files", "contract.sources:SourceFiles", content_hash(sources),
                                               value=sources)}
        return self._refs

    @property
    def recording_id(self) -> str:
        """One recording id per dataset and raw data, so the viewer merges every stage of the run."""
        return str(uuid.uuid5(uuid.NAMESPACE_URL, f"{self.pipeline.app_id}/{self.ds.name}/{self.refs['files'].hash}"))

    # -- planning ---------------------------------------------------------------------------------
    def _state(self, spec: StageSpec, upstream_stale: str = "") -> StageState:
        folder = self.out_dir / spec.name
        if any(i not in self.refs for i in spec.inputs):
            manifest = _read_manifest(folder)
            status = "stale" if manifest else "missing"
            return StageState(spec, None, status, upstream_stale or "an input is not computed", manifest)
        key, parts = stage_key(self.pipeline, spec, self.ds, {i: self.refs[i].hash for i in spec.inputs})
        manifest = _read_manifest(folder)
        if manifest is None:
            return StageState(spec, key, "missing", "never run", None, key_parts=parts)
        if not manifest:
            return StageState(spec, key, "stale", "its manifest.json is unreadable or incomplete", None,
                              key_parts=parts)
        if set(manifest["outputs"]) != set(spec.outputs) or not manifest["files"]:
            return StageState(spec, key, "stale", "its manifest.json does not list the stage's outputs and files",
                              None, key_parts=parts)
        if manifest.get("key") != key:
            return StageState(spec, key, "stale", _why_stale(manifest, parts), manifest, key_parts=parts)
        broken = _files_intact(folder, manifest)
        if broken:
            return StageState(spec, key, "stale", broken, manifest, key_parts=parts)
        return StageState(spec, key, "cached", "", manifest, key_parts=parts)

    def _adopt(self, state: StageState) -> None:
        # The type comes from the graph, never from the file: whoever can write an outputs folder must not
        # choose what ``lfd`` imports.
        for name, info in state.manifest["outputs"].items():
            self.refs[name] = ArtifactRef(name, state.spec.outputs[name], info["content_hash"],
                                          self.out_dir / state.spec.name)

    def status(self) -> list[StageState]:
        states = []
        blocked = ""
        for spec in self.pipeline.stages:
            st = self._state(spec, blocked)
            if st.status == "cached":
                self._adopt(st)
            elif not blocked:
                blocked = f"upstream stage '{spec.name}' is {st.status}"
            states.append(st)
        return states

    # -- running ----------------------------------------------------------------------------------
    def run(self, *, only: str | None = None, force: bool = False) -> list[StageState]:
        with self._locked():
            return self._run(only=only, force=force)

    def _locked(self):
        """A lock on the folder OUT/<dataset> itself (flock on its descriptor: no lock file is left behind) for
        the run: a second run of the same dataset waits (and says so) instead of racing it for the stage
        folders. Taking it also clears what dead runs left."""
        import contextlib
        import fcntl

        @contextlib.contextmanager
        def held():
            try:
                self.out_dir.mkdir(parents=True, exist_ok=True)
                fd = os.open(self.out_dir, os.O_RDONLY)
            except OSError as e:
                raise OutputError(f"{self.out_dir}: cannot create the output folder ({e.strerror})") from None
            try:
                free = shutil.disk_usage(self.out_dir).free
                if free < MIN_FREE:  # the recording writer blocks on a full disk instead of failing
                    raise OutputError(f"{self.out_dir}: only {free / 2**20:.1f} MiB free on its file system "
                                      f"(at least {MIN_FREE / 2**20:.0f} MiB needed to write the stages' outputs)")
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    self._say(f"[yellow]wait[/]   another lfd run holds {self.out_dir}; waiting for it")
                    fcntl.flock(fd, fcntl.LOCK_EX)
                self._clear_leftovers()
                yield
            finally:
                os.close(fd)  # releases the lock

        return held()

    def _clear_leftovers(self) -> None:
        """Remove ``.<stage>.tmp-<pid>`` folders whose process is gone (a killed run's half-written stage)."""
        for p in [*self.out_dir.glob(".*.tmp-*"), *self.out_dir.glob(".*.old-*")]:
            try:
                pid = int(p.name.rsplit("-", 1)[1])
            except ValueError:
                continue
            alive = pid == os.getpid()
            if not alive:
                try:
                    os.kill(pid, 0)
                    alive = True
                except ProcessLookupError:
                    alive = False
                except PermissionError:
                    alive = True
            if not alive:
                shutil.rmtree(p, ignore_errors=True) if p.is_dir() else p.unlink(missing_ok=True)

    def _run(self, *, only: str | None = None, force: bool = False) -> list[StageState]:
        plan = self.pipeline.upstream(only) if only else self.pipeline.stages
        states = []
        for spec in plan:
            t0 = time.perf_counter()
            st = self._state(spec)
            if st.status == "cached" and not (force and (only is None or spec.name == only)):
                self._adopt(st)
                st.seconds = time.perf_counter() - t0  # checking the cache entry; the manifest has the original
                self._say(f"[green]cached[/] {spec.name}")
            else:
                reason = "forced" if st.status == "cached" else st.reason
                self._say(f"[yellow]run[/]    {spec.name} ({reason})")
                st.seconds = self._execute(spec, st)
                st.status, st.reason = "ran", reason
                self._say(f"[green]done[/]   {spec.name} in {st.seconds:.2f} s")
            states.append(st)
        self._write_report(states)
        return states

    def _say(self, msg: str) -> None:
        if self.console is not None:
            self.console.print(msg)

    def _progress(self, iterable, description="", total=None):
        if self.console is None or not self.console.is_terminal:  # no bars in logs and pipes
            return iterable
        from rich.progress import track

        return track(iterable, description=description or "working", total=total, console=self.console,
                     transient=True)

    def _execute(self, spec: StageSpec, st: StageState) -> float:
        t0 = time.perf_counter()
        t_compute = t_record = 0.0
        func = import_object(spec.func)
        params = _params(self.ds, spec)
        parts = _config_parts(self.ds, spec)
        inputs = {i: self.refs[i].get() for i in spec.inputs}
        ctx = RunContext(jobs=self.jobs, progress=self._progress)
        try:
            outputs, metrics = func(**inputs, params=params, ctx=ctx, **parts)
        except InputError:
            raise
        except ConfigError as e:  # a stage found a dataset key it cannot use: name the file and the line
            line = locate_key(self.ds.toml_path.read_text(), e.key) if e.key else None
            where = f"{self.ds.toml_path}:{line}" if line else f"{self.ds.toml_path}"
            raise ConfigError(f"{where}: {e}", e.key) from None
        except Exception as e:  # a bug, not bad input: exit 1 with the stage named
            raise StageFailure(spec.name, e) from e
        t_compute = time.perf_counter() - t0
        if set(outputs) != set(spec.outputs):
            raise StageFailure(spec.name, RuntimeError(
                f"returned outputs {sorted(outputs)}, the graph declares {sorted(spec.outputs)}"))

        self.out_dir.mkdir(parents=True, exist_ok=True)
        final = self.out_dir / spec.name
        tmp = self.out_dir / f".{spec.name}.tmp-{os.getpid()}"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir()
        try:
            out_info, files = {}, []
            for name, art in outputs.items():
                files += save_artifact(art, tmp, name)
                out_info[name] = {"type": spec.outputs[name], "content_hash": content_hash(art)}
            if spec.record:
                t1 = time.perf_counter()
                files.append(self._record(spec, tmp, outputs, inputs, params, parts,
                                          warnings=(metrics or {}).get("warnings") or []))
                t_record = time.perf_counter() - t1
            seconds = time.perf_counter() - t0
            manifest = {
                "stage": spec.name,
                "version": spec.version,
                "key": st.key,
                "code_hash": st.key_parts["code"],
                "code_modules": st.key_parts["code_modules"],
                "libraries": st.key_parts["libraries"],
                "params": st.key_parts["params"],
                "config": st.key_parts["config"],
                "inputs": st.key_parts["inputs"],
                "outputs": out_info,
                "files": {p.name: hash_file(p) for p in files},
                "metrics": metrics,
                "seconds": round(seconds, 4),
                "compute_seconds": round(t_compute, 4),
                "record_seconds": round(t_record, 4),
                "recording_id": self.recording_id if spec.record else None,
                "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            }
            _write_json_atomic(tmp / MANIFEST, manifest)
            old = self.out_dir / f".{spec.name}.old-{os.getpid()}"
            if final.exists():
                final.rename(old)
            tmp.rename(final)
            shutil.rmtree(old, ignore_errors=True)
        except OSError as e:  # a full or read-only folder: nothing half-written is kept, the folder is named
            shutil.rmtree(tmp, ignore_errors=True)
            raise OutputError(f"{self.out_dir}: cannot write stage {spec.name}'s outputs "
                              f"({e.strerror or e}{': ' + str(e.filename) if e.filename else ''})") from e
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        st.manifest = manifest
        for name, art in outputs.items():
            self.refs[name] = ArtifactRef(name, spec.outputs[name], out_info[name]["content_hash"], final, art)
        return seconds

    def _record(self, spec, folder, outputs, inputs, params, parts, warnings=()) -> Path:
        import rerun as rr
        import rerun.blueprint as rrb

        # One explicit stream per output file; never the global recording. Properties off: they carry
        # the wall-clock start time, which would make every file differ for the same content.
        # The batcher cuts chunks by size only (its default also cuts every 200 ms of wall time, so the same
        # content came out in different chunks from run to run).
        rec = rr.RecordingStream(self.pipeline.app_id, recording_id=self.recording_id, send_properties=False,
                                 batcher_config=rr.ChunkBatcherConfig(flush_tick=1e6))
        # Strict: a view that logs something Rerun refuses fails the stage (otherwise it is a warning and a
        # silently missing entity in the file).
        strict = rr.strict_mode()
        rr.set_strict_mode(True)
        # Rerun keeps the time a view set (set_time) per thread, not per stream: without a reset, the timelines
        # of the stage recorded before (bic_select's "K") end up on this stage's data.
        rec.reset_time()
        try:
            blueprint = import_object(spec.record)(rec, outputs=outputs, inputs=inputs, params=params, **parts)
            rec.reset_time()
        except Exception as e:
            raise StageFailure(spec.name, RuntimeError(f"its recording: {type(e).__name__}: {e}")) from e
        finally:
            rr.set_strict_mode(strict)
        if warnings:
            # What the stage doubts, where the data is: a panel under the stage's own views, and a log entry.
            text = "\n".join(f"- {w}" for w in warnings)
            rec.log(WARNINGS, rr.TextDocument(f"## {spec.name}: {len(warnings)} warning(s)\n\n{text}",
                                              media_type=rr.MediaType.MARKDOWN), static=True)
            for w in warnings:
                rec.log(f"{WARNINGS}/log", rr.TextLog(w, level=rr.TextLogLevel.WARN), static=True)
            if blueprint is not None and blueprint.root_container is not None:
                blueprint.root_container = rrb.Vertical(
                    blueprint.root_container, rrb.TextDocumentView(origin=WARNINGS, name="warnings"),
                    row_shares=[5, 1])
        if blueprint is not None:
            blueprint.collapse_panels = True  # the views get the window; the panels are a click away
        path = folder / f"{spec.name}.rrd"
        rec.save(str(path), default_blueprint=blueprint)
        rec.flush()
        rec.disconnect()
        return path

    def _verdicts(self, states: list[StageState]) -> tuple[dict[str, dict], str]:
        """Scenario name -> verdict from the stage the graph says judges them, and why there are none."""
        judge = next((s for s in self.pipeline.stages if s.verdicts), None)
        if judge is None:
            return {}, "not evaluated: no stage of this pipeline judges scenarios"
        if judge.name not in {st.spec.name for st in states} or judge.verdicts not in self.refs:
            return {}, f"not evaluated: stage '{judge.name}' did not run (see --only)"
        return {v["scenario"]: v for v in self.refs[judge.verdicts].get().verdicts()}, \
            f"not judged by stage '{judge.name}'"

    def _write_report(self, states: list[StageState]) -> None:
        verdicts, missing = self._verdicts(states) if self.pipeline.scenarios else ({}, "")
        scenarios = []
        for sc in (getattr(self.ds.config, self.pipeline.scenarios) if self.pipeline.scenarios else ()) or ():
            d = _jsonable(sc)
            d["verdict"] = verdicts.get(d.get("name")) or {"met": None, "outcome": missing}
            scenarios.append(d)
        met = [s["verdict"]["met"] for s in scenarios]
        warnings = [{"stage": st.spec.name, "warning": w} for st in states
                    for w in ((st.manifest or {}).get("metrics") or {}).get("warnings", [])]
        report = {
            "dataset": self.ds.name,
            "dataset_folder": str(self.ds.folder),
            "recording_id": self.recording_id,
            "stages": [{"stage": st.spec.name, "status": st.status, "reason": st.reason, "key": st.key,
                        "seconds": round(st.seconds, 4),
                        "computed_seconds": (st.manifest or {}).get("seconds"),
                        "metrics_summary": ((st.manifest or {}).get("metrics") or {}).get("summary")}
                       for st in states],
            "warnings": warnings,
            "scenarios": scenarios,
            # One row per scenario: what was expected, what came, why, and the judging stage's headline figures.
            "table": [{"scenario": s.get("name"), "expect": s.get("expect"), "outcome": s["verdict"]["outcome"],
                       "met": s["verdict"]["met"], "reason": s["verdict"].get("reason"),
                       **(s["verdict"].get("summary") or {})} for s in scenarios],
            # True only when every scenario was judged and met its expect: one missed or not judged is False
            # (``unjudged`` counts the latter).
            "all_met": all(m is True for m in met),
            "unjudged": sum(m is None for m in met),
        }
        self.report = report
        try:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            _write_json_atomic(self.out_dir / "report.json", report)
        except OSError as e:
            if all(st.status == "cached" for st in states):  # nothing new to keep: report without writing
                self._say(f"[yellow]note[/]   {self.out_dir / 'report.json'} not written ({e.strerror}); "
                          f"every stage was cached")
                return
            raise OutputError(f"{self.out_dir / 'report.json'}: cannot write it ({e.strerror})") from None


#: The entity of a recording that holds the stage's warnings (the runner writes it; views leave it alone).
WARNINGS = "/stage_warnings"


MIN_FREE = 64 * 2**20  # bytes a run needs free where it writes (Baxter's playback recording is 49 MB)


class OutputError(OSError):
    """The outputs cannot be written (a read-only or full folder, ``--out`` naming a file): exit 2, naming it."""


class StageFailure(RuntimeError):
    def __init__(self, stage: str, error: BaseException):
        self.stage, self.error = stage, error
        tb = "".join(traceback.format_exception(error)).rstrip()
        super().__init__(f"stage '{stage}' failed: {type(error).__name__}: {error}\n{tb}")


def _json_value(obj: Any) -> Any:
    """numpy scalars and arrays as JSON numbers and lists (``default=str`` would write them as strings)."""
    import numpy as np

    if isinstance(obj, (np.bool_, np.integer, np.floating)):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable: {obj!r}")


def _write_json_atomic(path: Path, obj: Any) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(json.dumps(obj, indent=1, sort_keys=False, allow_nan=False, default=_json_value))
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


__all__ = ["OutputError", "Runner", "RunContext", "StageFailure", "load_dataset"]

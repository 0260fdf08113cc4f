"""The ``lfd`` command line. Heavy imports (numpy, rerun, the stages) happen inside the commands, so
``lfd --help`` answers at once.

Exit codes: 0 done and every scenario checked and met its ``expect``; 2 bad input or configuration; 3 done but a
scenario missed its ``expect`` or was not checked (a full run; with --only a warning); 1 anything else.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  help="lfd-pipeline: recorded demonstrations -> a generalised robot movement, "
                       "every stage cached and logged to Rerun .rrd files.")

GRAPH = "stages.graph:PIPELINE"
EXIT_ERROR, EXIT_BAD_INPUT, EXIT_EXPECT_MISSED = 1, 2, 3


def _console():
    from rich.console import Console

    return Console(stderr=True, highlight=False)


def _runner(dataset: Path, out: Path, jobs: int | None, console):
    from pipeline.graph import import_object
    from pipeline.runner import Runner

    return Runner(import_object(GRAPH), dataset, out, jobs=jobs, console=console)


def _guard(fn):
    """Map the runner's errors to exit codes with one clear message."""
    console = _console()
    try:
        return fn(console)
    except typer.Exit:
        raise
    except KeyboardInterrupt:
        console.print("[red]interrupted[/]: nothing half-written was kept")
        raise typer.Exit(EXIT_ERROR)
    except Exception as e:
        from contract.errors import ConfigError, InputError
        from pipeline.runner import OutputError, StageFailure

        if isinstance(e, (InputError, ConfigError, OutputError)):
            print(f"error: {e}", file=sys.stderr)
            raise typer.Exit(EXIT_BAD_INPUT)
        if isinstance(e, StageFailure):
            print(f"error: {e}", file=sys.stderr)
            raise typer.Exit(EXIT_ERROR)
        raise


@app.command()
def run(
    datasets: list[Path] = typer.Argument(..., help="dataset folder(s) holding dataset.toml, run in order in "
                                          "one process"),
    out: Path = typer.Option(Path("outputs"), "--out", help="output root; results go to OUT/<dataset>/"),
    only: Optional[str] = typer.Option(None, "--only", help="run up to and including this stage"),
    force: bool = typer.Option(False, "--force", help="recompute even when cached (with --only: that stage)"),
    jobs: Optional[int] = typer.Option(None, "--jobs", min=1, help="threads a stage may use (default: the "
                                       "cores this process may run on)"),
):
    """Run the pipeline on each DATASET (cached stages are not recomputed). Bad input stops at that
    dataset (exit 2); a missed scenario expectation does not stop the others (exit 3 at the end)."""

    def go(console):
        missed_any = False
        for dataset in datasets:
            r = _runner(dataset, out, jobs, console)
            r.run(only=only, force=force)
            print(f"outputs in {r.out_dir}  (view: lfd view {dataset} --out {out})", file=sys.stderr)
            for w in r.report["warnings"]:
                print(f"warning: {dataset}: {w['stage']}: {w['warning']}", file=sys.stderr)
            unjudged = [s for s in r.report["scenarios"] if s["verdict"]["met"] is None]
            if unjudged:
                print(f"warning: {dataset}: {len(unjudged)} scenario(s) not checked "
                      f"({unjudged[0]['verdict']['outcome']}): {', '.join(s['name'] for s in unjudged)}",
                      file=sys.stderr)
                missed_any = missed_any or only is None  # a full run that leaves one unchecked is not a success
            judged = [s for s in r.report["scenarios"] if s["verdict"]["met"] is not None]
            if judged:
                print(_verdict_table(judged), file=sys.stderr)
            missed = [s["name"] for s in judged if s["verdict"]["met"] is False]
            if missed:
                print(f"{dataset}: scenarios that missed their expect: {', '.join(missed)}", file=sys.stderr)
                missed_any = True
        if missed_any:
            raise typer.Exit(EXIT_EXPECT_MISSED)

    _guard(go)


def _verdict_table(scenarios: list[dict]) -> str:
    """scenario | expected | got | reason, one line each (the reason cut to fit a terminal)."""
    w = max(8, *(len(s["name"]) for s in scenarios))
    lines = [f"{'scenario':<{w}}  expected  got       reason"]
    for s in scenarios:
        v = s["verdict"]
        mark = "" if v["met"] else "  <- MISSED"
        lines.append(f"{s['name']:<{w}}  {s['expect']:<8}  {v['outcome']:<8}  {v['reason'][:110]}{mark}")
    return "\n".join(lines)


@app.command()
def status(
    dataset: Path = typer.Argument(..., help="dataset folder holding dataset.toml"),
    out: Path = typer.Option(Path("outputs"), "--out", help="output root"),
):
    """Print each stage as cached, stale (with the reason) or missing."""

    def go(console):
        r = _runner(dataset, out, 1, None)
        states = r.status()
        for st in states:
            line = f"{st.spec.name:<14} {st.status:<8}"
            if st.reason and st.status != "cached":
                line += f" {st.reason}"
            print(line)
        if not r.out_dir.is_dir():
            print(f"(looked in {r.out_dir.resolve()}: nothing there; --out decides where results are, "
                  f"as it did for `lfd run`)", file=sys.stderr)

    _guard(go)


def _recordings(r, dataset: Path, stage: str | None) -> list[Path]:
    files = sorted(r.out_dir.glob("*/*.rrd"), key=lambda p: [s.name for s in r.pipeline.stages].index(p.parent.name)
                   if p.parent.name in [s.name for s in r.pipeline.stages] else 99)
    if stage is not None:
        names = [s.name for s in r.pipeline.stages if s.record]
        if stage not in names:
            print(f"error: --stage {stage}: not a stage with a recording (stages: {', '.join(names)})",
                  file=sys.stderr)
            raise typer.Exit(EXIT_BAD_INPUT)
        files = [p for p in files if p.parent.name == stage]
    if not files:
        print(f"error: no recordings{f' of {stage}' if stage else ''} under {r.out_dir}; run `lfd run {dataset}` first",
              file=sys.stderr)
        raise typer.Exit(EXIT_BAD_INPUT)
    return files


@app.command()
def view(
    dataset: Path = typer.Argument(..., help="dataset folder holding dataset.toml"),
    out: Path = typer.Option(Path("outputs"), "--out", help="output root"),
    stage: Optional[str] = typer.Option(None, "--stage", help="only this stage's recording"),
    web: bool = typer.Option(False, "--web", help="serve the web viewer on 127.0.0.1 instead of opening the "
                             "native one (for a machine without a screen: forward the port, e.g. ssh -L)"),
    port: int = typer.Option(0, "--port", min=0, max=65535, help="with --web: the web viewer's HTTP port "
                             "(default: a free one)"),
):
    """Open every stage's recording of DATASET in the Rerun viewer (or, with --web, serve it)."""

    def go(console):
        import subprocess

        from pipeline import viewer

        r = _runner(dataset, out, 1, None)
        files = _recordings(r, dataset, stage)
        if not web:
            raise typer.Exit(subprocess.call([viewer.rerun_exe(), *map(str, files)]))
        import signal

        def stop(*_):
            raise KeyboardInterrupt

        signal.signal(signal.SIGTERM, stop)  # a supervisor's stop ends the viewer too
        proc, url = viewer.serve_web(files, web_port=port)
        print(f"web viewer: {url}\n(serving {len(files)} recording(s) on 127.0.0.1 only; Ctrl-C stops it)",
              file=sys.stderr, flush=True)
        try:
            code = proc.wait()
        except KeyboardInterrupt:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
            code = 0
        raise typer.Exit(code)

    _guard(go)


@app.command()
def preview(
    dataset: Path = typer.Argument(..., help="dataset folder holding dataset.toml"),
    out: Path = typer.Option(Path("outputs"), "--out", help="output root"),
    stage: Optional[str] = typer.Option(None, "--stage", help="only this stage's recording"),
):
    """Render every stage's recording of DATASET headless with the real viewer into a PNG beside it
    (OUT/<dataset>/<stage>/preview.png): for a server, a CI log or a pull request."""

    def go(console):
        import subprocess

        from pipeline import viewer

        r = _runner(dataset, out, 1, None)
        for rrd in _recordings(r, dataset, stage):
            png = rrd.with_name("preview.png")
            try:
                seconds = viewer.screenshot(rrd, png)
            except (RuntimeError, OSError, subprocess.SubprocessError) as e:
                print(f"error: {e}", file=sys.stderr)
                raise typer.Exit(EXIT_ERROR)
            print(f"preview {rrd.parent.name:<13} {png}  ({seconds:.1f} s)", file=sys.stderr, flush=True)

    _guard(go)


@app.command()
def lock(
    dataset: Path = typer.Argument(..., help="dataset folder holding dataset.toml"),
    out: Path = typer.Option(Path("outputs"), "--out", help="output root (cached stages are reused)"),
):
    """Run DATASET (cached stages reused) and write DATASET/lfd.lock: each stage's key and the content hashes
    of its outputs and recordings, for `lfd verify`."""

    def go(console):
        from pipeline import lock as lk

        r = _runner(dataset, out, None, console)
        states = r.run()
        path = lk.write(dataset, lk.entries(r, states))
        print(f"wrote {path} ({len(states)} stages)", file=sys.stderr)

    _guard(go)


@app.command()
def verify(
    dataset: Path = typer.Argument(..., help="dataset folder holding dataset.toml and lfd.lock"),
    out: Path = typer.Option(Path("outputs"), "--out", help="output root holding the locked outputs, if it still "
                             "does (for the first differing array and index)"),
):
    """Recompute DATASET from nothing in a temporary folder and compare every stage's outputs with its
    lfd.lock: exit 0 when all are identical, 3 listing each stage, output, array and first index that differ."""

    def go(console):
        from pipeline import lock as lk
        from pipeline.graph import import_object

        problems, seconds = lk.verify(import_object(GRAPH), dataset, locked_out=out)
        for p in problems:
            print(f"differs: {p}" if not p.startswith("note:") else p, file=sys.stderr)
        if any(not p.startswith("note:") for p in problems):
            print(f"{dataset}: not reproduced ({seconds:.1f} s)", file=sys.stderr)
            raise typer.Exit(EXIT_EXPECT_MISSED)
        print(f"{dataset}: every stage reproduced bit for bit ({seconds:.1f} s)", file=sys.stderr)

    _guard(go)


def main() -> None:
    app()


if __name__ == "__main__":
    main()

"""The Rerun viewer as a tool: headless screenshots of a recording (``lfd preview``) and the web viewer served on
127.0.0.1 (``lfd view --web``). Knows recordings and processes, nothing of what is in them.

A screenshot is taken by the real viewer (``rerun FILE --screenshot-to PNG``), with a viewer of its own (``--new``:
a viewer already listening on the default port would otherwise take the file and no screenshot is taken). On a
machine without a display it runs under ``xvfb-run`` and renders with Mesa's software Vulkan (lavapipe) when that
is installed (Debian: ``apt-get install xvfb mesa-vulkan-drivers``)."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

from contract.errors import InputError

LAVAPIPE = Path("/usr/share/vulkan/icd.d/lvp_icd.x86_64.json")
WINDOW = (1400, 900)


def rerun_exe() -> str:
    """The viewer binary of this environment's rerun-sdk (the ``rerun`` script beside the interpreter is a Python
    wrapper that does not pass a SIGTERM on: stopping it would orphan the viewer), else ``rerun`` on PATH."""
    try:
        import rerun_cli

        binary = Path(rerun_cli.__file__).with_name("rerun.exe" if sys.platform.startswith("win") else "rerun")
        if binary.is_file():
            return str(binary)
    except ImportError:
        pass
    here = Path(sys.executable).with_name("rerun")
    return str(here) if here.is_file() else (shutil.which("rerun") or "rerun")


def _headless() -> tuple[list[str], dict]:
    """The command prefix and environment that give the viewer a screen here."""
    env = dict(os.environ)
    # The viewer shows its log warnings (running in a container, software rasteriser) as toasts over the views.
    env.setdefault("RUST_LOG", "error")
    if LAVAPIPE.is_file() and "VK_ICD_FILENAMES" not in env:
        env["VK_ICD_FILENAMES"] = str(LAVAPIPE)
    if env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"):
        return [], env
    xvfb = shutil.which("xvfb-run")
    if xvfb is None:
        raise InputError("no display and no xvfb-run to give the viewer one: install it (Debian: apt-get install "
                         "xvfb mesa-vulkan-drivers) or run where a display is set")
    # Xvfb starts the pointer at the screen's centre: a screen four times the window (which the viewer draws at
    # twice its size here) keeps it off the views (a pointer over a view draws its hover tooltip into the shot).
    return [xvfb, "-a", "-s", f"-screen 0 {4 * WINDOW[0] + 400}x{4 * WINDOW[1] + 400}x24"], env


def screenshot(rrd: Path, png: Path, *, window=WINDOW, timeout: float = 240.0) -> float:
    """Render ``rrd`` with its default blueprint into ``png`` (written whole or not at all); the seconds taken."""
    prefix, env = _headless()
    tmp = png.with_name(f".{png.name}.tmp-{os.getpid()}.png")
    t0 = time.perf_counter()
    try:
        p = subprocess.run([*prefix, rerun_exe(), str(rrd), "--new", "--bind", "127.0.0.1", "--hide-welcome-screen",
                            "--window-size", f"{window[0]}x{window[1]}", "--screenshot-to", str(tmp)],
                           env=env, capture_output=True, text=True, timeout=timeout)
        if p.returncode != 0 or not tmp.is_file() or tmp.stat().st_size == 0:
            tail = "\n".join((p.stderr or p.stdout).strip().splitlines()[-5:])
            raise RuntimeError(f"{rrd}: the viewer took no screenshot (exit {p.returncode}): {tail}")
        os.replace(tmp, png)
    finally:
        tmp.unlink(missing_ok=True)
    return time.perf_counter() - t0


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve_web(files, *, web_port: int = 0, grpc_port: int = 0) -> tuple[subprocess.Popen, str]:
    """Start the web viewer on 127.0.0.1 holding ``files``: (the process, the address to open)."""
    web_port = web_port or free_port()
    grpc_port = grpc_port or free_port()
    proc = subprocess.Popen([rerun_exe(), "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web_port),
                             "--port", str(grpc_port), *map(str, files)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    url = f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc_port}%2Fproxy"
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"the web viewer stopped at start (exit {proc.returncode}): "
                               f"{(proc.stderr.read() or '').strip()[-400:]}")
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", web_port)) == 0:
                return proc, url
        time.sleep(0.1)
    proc.kill()
    raise RuntimeError(f"the web viewer did not listen on 127.0.0.1:{web_port} within 30 s")

"""Where a recording goes: an ``.rrd`` file (headless), the native viewer, or the web viewer.

Every function takes a *builder*, ``build(rec) -> Blueprint``, that logs into an explicit
``RecordingStream`` (never rerun's global one) and returns the layout to send with it.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Callable
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb

from tpi_logs.atomic import atomic_path
from tpi_logs.errors import OutputError, TpiError
from tpi_logs.lifetime import die_with_parent, terminate_on_signals
from tpi_logs.viewer.layout import APPLICATION_ID

Builder = Callable[[rr.RecordingStream], rrb.Blueprint]
DEFAULT_BIND = "127.0.0.1"
DEFAULT_GRPC_PORT = 9876
DEFAULT_WEB_PORT = 9090
NO_DISPLAY = (
    "no display ($DISPLAY is unset): `tpi-logs view --serve LOG` prints a URL that opens it in a "
    "browser; `tpi-logs view --save FILE.rrd LOG` writes a recording to open elsewhere"
)


def new_recording() -> rr.RecordingStream:
    """A fresh recording of the tpi-logs application with its own id."""
    return rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4())


def _record(rec: rr.RecordingStream, build: Builder) -> None:
    """Run the builder, send its blueprint, and close the sinks so everything is written."""
    try:
        rec.send_blueprint(build(rec), make_active=True, make_default=True)
    finally:
        rec.flush()
        rec.disconnect()


def save_rrd(path: Path, build: Builder, *, overwrite: bool = False) -> Path:
    """Write the recording and its blueprint to ``path``: whole, on disk, or not at all.

    The recording goes to rerun's in-memory binary stream and is written by Python (so a full
    disk is an ``OutputError``, never a truncated file reported as written; rerun's own file
    sink can neither report nor survive that), flushed, then published (:mod:`tpi_logs.atomic`):
    an existing file only with ``overwrite``, a folder never.
    """
    path = Path(path)
    if path.suffix != ".rrd":
        raise TpiError(f"{path}: a rerun recording must end in .rrd")
    try:
        with atomic_path(path, overwrite=overwrite) as tmp:
            rec = new_recording()
            stream = rr.binary_stream(rec)
            try:
                rec.send_blueprint(build(rec), make_active=True, make_default=True)
            finally:
                rec.flush()
                rec.disconnect()
                data = stream.read(flush=True) or b""  # also on failure: rerun warns of unread data
            with open(tmp, "wb") as f:
                f.write(data)
            del data
    except OSError as exc:
        raise OutputError(path, f"cannot write the recording ({exc.strerror or exc})") from None
    return path


def has_display() -> bool:
    """Whether a native window can open: a display on Linux, always elsewhere."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def viewer_hint(log: Path, rrd: Path | None = None) -> str:
    """How to look at ``log`` (and the recording ``rrd``, if one was saved) right now."""
    if has_display():
        shown = f"`rerun {rrd}`" if rrd is not None else f"`tpi-logs view {log}`"
        return f"view it: {shown}, or in a browser: `tpi-logs view --serve {log}`"
    text = f"no display: `tpi-logs view --serve {log}` prints a URL that opens it in a browser"
    if rrd is not None:
        text += f"; copy {rrd} to a machine with a display and run `rerun {rrd}`"
    return text


def open_viewer(build: Builder, *, port: int = DEFAULT_GRPC_PORT) -> None:
    """Spawn the native rerun viewer and stream the recording into it."""
    if not has_display():
        raise TpiError(NO_DISPLAY)
    rec = new_recording()
    rec.spawn(port=port)
    _record(rec, build)


def rerun_executable() -> list[str]:
    """The rerun binary bundled with the installed rerun-sdk (``$RERUN_CLI_PATH`` overrides).

    Run directly, not through ``python -m rerun_cli``, so stopping it stops the server.
    """
    import rerun_cli

    path = os.environ.get("RERUN_CLI_PATH") or str(Path(rerun_cli.__file__).parent / "rerun")
    return [path]


def _host(bind: str) -> str:
    """The address of ``bind`` to connect to: a wildcard (0.0.0.0, ::) as 127.0.0.1."""
    host = "127.0.0.1" if bind in ("", "0.0.0.0", "::") else bind
    return f"[{host}]" if ":" in host else host


def proxy_url(bind: str = DEFAULT_BIND, *, port: int = DEFAULT_GRPC_PORT) -> str:
    """The gRPC proxy of the rerun server on ``port``: ``rerun+http://HOST:PORT/proxy``."""
    return f"rerun+http://{_host(bind)}:{port}/proxy"


def viewer_url(
    bind: str = DEFAULT_BIND, *, port: int = DEFAULT_GRPC_PORT, web_port: int = DEFAULT_WEB_PORT
) -> str:
    """The address that opens the served recording in a browser (not rerun's welcome screen).

    The web viewer on ``web_port`` loads the recording from the gRPC proxy on ``port``, named in
    its ``url`` query parameter: ``http://HOST:WEB/?url=rerun%2Bhttp%3A%2F%2FHOST%3APORT%2Fproxy``
    (rerun 0.41). A wildcard ``bind`` (0.0.0.0, ::) is shown as 127.0.0.1.
    """
    from urllib.parse import quote

    proxy = quote(proxy_url(bind, port=port), safe="")
    return f"http://{_host(bind)}:{web_port}/?url={proxy}"


def serve_command(
    rrd: Path | None,
    *,
    bind: str = DEFAULT_BIND,
    port: int = DEFAULT_GRPC_PORT,
    web_port: int = DEFAULT_WEB_PORT,
) -> list[str]:
    """The rerun command line that hosts ``rrd`` in the bundled web viewer on ``bind``; with
    ``rrd`` None a proxy that serves what is sent to it (``proxy_url``)."""
    return [
        *rerun_executable(),
        "--serve-web",
        "--bind",
        bind,
        "--port",
        str(port),
        "--web-viewer-port",
        str(web_port),
        *([] if rrd is None else [str(rrd)]),
    ]


def port_taken(bind: str, port: int) -> bool:
    """Whether something already listens on (or holds) TCP ``port`` of ``bind``."""
    family = socket.AF_INET6 if ":" in bind else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((bind, port))
        except OSError:
            return True
    return False


def _listening(bind: str, port: int) -> bool:
    host = "127.0.0.1" if bind in ("0.0.0.0", "") else "::1" if bind == "::" else bind
    try:
        with socket.create_connection((host, port), timeout=0.5):
            return True
    except OSError:
        return False


def _last_line(path: Path) -> str:
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").strip().splitlines()
    except OSError:
        return ""
    return lines[-1].strip() if lines else ""


def serve(
    build: Builder,
    *,
    save: Path | None = None,
    overwrite: bool = False,
    bind: str = DEFAULT_BIND,
    port: int = DEFAULT_GRPC_PORT,
    web_port: int = DEFAULT_WEB_PORT,
    startup_timeout: float = 60.0,
) -> int:
    """Serve the recording on the web viewer until stopped (with ``save``, written there first:
    the builder then runs twice, once for the file and once for the server).

    Both ports are checked first (a taken one is an ``OutputError``). The rerun server starts
    as a proxy without a file and the recording is sent to it over gRPC, where it stays for
    every viewer that connects: rerun 0.41 serving a file (``--serve-web FILE.rrd``, or the file
    on stdin) keeps a core busy for as long as it runs, a proxy that was sent the same
    recording idles. The URL is printed only once the server accepts connections and holds the
    recording. The server dies with this process: Ctrl-C, SIGTERM, SIGHUP, and on Linux a
    ``kill -9`` too (``PR_SET_PDEATHSIG``). Blocks until the server exits; returns its exit code
    (0 after Ctrl-C).
    """
    for name, number in (("--port", port), ("--web-port", web_port)):
        if port_taken(bind, number):
            raise OutputError(f"{bind}:{number}", f"port in use, choose another {name}")
    if save is not None:
        save_rrd(save, build, overwrite=overwrite)
    with tempfile.TemporaryDirectory(prefix="tpi-logs-view-") as folder:
        server_log = open(Path(folder) / "server.log", "wb")  # noqa: SIM115 - closed below
        with terminate_on_signals(), server_log:
            server = subprocess.Popen(  # its own banner names other URLs: kept out of the terminal
                serve_command(None, bind=bind, port=port, web_port=web_port),
                stdout=server_log,
                stderr=subprocess.STDOUT,
                preexec_fn=die_with_parent if sys.platform.startswith("linux") else None,
            )
            try:
                deadline = time.monotonic() + startup_timeout
                while not (_listening(bind, web_port) and _listening(bind, port)):
                    if server.poll() is not None:
                        said = _last_line(Path(folder) / "server.log")
                        raise OutputError(
                            f"{bind}:{web_port}",
                            f"the rerun server exited ({server.returncode}) before it listened"
                            + (f": {said}" if said else ""),
                        )
                    if time.monotonic() > deadline:
                        raise OutputError(
                            f"{bind}:{web_port}",
                            f"the rerun server did not listen within {startup_timeout:.0f} s",
                        )
                    time.sleep(0.1)
                rec = new_recording()
                rec.connect_grpc(proxy_url(bind, port=port))
                _record(rec, build)
                url = viewer_url(bind, port=port, web_port=web_port)
                print(f"open {url} in a browser (Ctrl-C to stop)", file=sys.stderr)
                return server.wait()
            except KeyboardInterrupt:
                return 0
            finally:
                if server.poll() is None:
                    server.terminate()
                    try:
                        server.wait(timeout=10)
                    except subprocess.TimeoutExpired:
                        server.kill()
                        server.wait()

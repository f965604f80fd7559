"""Where a recording goes: an ``.rrd`` file (headless), the native viewer, or the web viewer.

Every function takes a *builder*, ``build(rec) -> Blueprint``, that logs into an explicit
``RecordingStream`` (never rerun's global one) and returns the layout to send with it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import uuid
from collections.abc import Callable
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb

from tpi_logs.atomic import atomic_path
from tpi_logs.errors import TpiError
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


def save_rrd(path: Path, build: Builder) -> Path:
    """Write the recording and its blueprint to ``path`` (temporary file, then rename)."""
    path = Path(path)
    if path.suffix != ".rrd":
        raise TpiError(f"{path}: a rerun recording must end in .rrd")
    with atomic_path(path) as tmp:
        rec = new_recording()
        rec.save(tmp)
        _record(rec, build)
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


def viewer_url(
    bind: str = DEFAULT_BIND, *, port: int = DEFAULT_GRPC_PORT, web_port: int = DEFAULT_WEB_PORT
) -> str:
    """The address that opens the served recording in a browser (not rerun's welcome screen).

    The web viewer on ``web_port`` loads the recording from the gRPC proxy on ``port``, named in
    its ``url`` query parameter: ``http://HOST:WEB/?url=rerun%2Bhttp%3A%2F%2FHOST%3APORT%2Fproxy``
    (rerun 0.41). A wildcard ``bind`` (0.0.0.0, ::) is shown as 127.0.0.1.
    """
    from urllib.parse import quote

    host = "127.0.0.1" if bind in ("", "0.0.0.0", "::") else bind
    host = f"[{host}]" if ":" in host else host
    proxy = quote(f"rerun+http://{host}:{port}/proxy", safe="")
    return f"http://{host}:{web_port}/?url={proxy}"


def serve_command(
    rrd: Path,
    *,
    bind: str = DEFAULT_BIND,
    port: int = DEFAULT_GRPC_PORT,
    web_port: int = DEFAULT_WEB_PORT,
) -> list[str]:
    """The rerun command line that hosts ``rrd`` in the bundled web viewer on ``bind``."""
    return [
        *rerun_executable(),
        "--serve-web",
        "--bind",
        bind,
        "--port",
        str(port),
        "--web-viewer-port",
        str(web_port),
        str(rrd),
    ]


def serve(
    build: Builder,
    *,
    save: Path | None = None,
    bind: str = DEFAULT_BIND,
    port: int = DEFAULT_GRPC_PORT,
    web_port: int = DEFAULT_WEB_PORT,
) -> int:
    """Record to ``save`` (or a temporary file) and serve it on the web viewer until stopped.

    Blocks until the rerun server exits (Ctrl-C); returns its exit code.
    """
    with tempfile.TemporaryDirectory(prefix="tpi-logs-view-") as folder:
        rrd = save_rrd(save if save is not None else Path(folder) / "view.rrd", build)
        url = viewer_url(bind, port=port, web_port=web_port)
        print(f"open {url} in a browser (Ctrl-C to stop)", file=sys.stderr)
        server = subprocess.Popen(serve_command(rrd, bind=bind, port=port, web_port=web_port))
        previous = signal.signal(signal.SIGTERM, _exit_on_sigterm)
        try:
            return server.wait()
        except KeyboardInterrupt:
            return 0
        finally:
            signal.signal(signal.SIGTERM, previous)
            if server.poll() is None:
                server.terminate()
                server.wait(timeout=10)


def _exit_on_sigterm(signum: int, frame: object) -> None:
    """SIGTERM unwinds like Ctrl-C, so the rerun server is stopped and the temp file removed."""
    raise SystemExit(128 + signum)

"""Screenshots of a plan in rerun's web viewer, for the docs: ``python docs/make_screenshots.py``.

Plans the bundled experiment-5 task of subject 2 from subject 1's template (a fresh store in a
temporary folder), then opens in headless Chromium (the DevTools client of the test suite):

- ``docs/screenshots/view_planned_log.png``: ``tpi-logs view --serve`` of the planned log, the
  plan's overlays on the camera frames, the legend and the plan's facts;
- ``docs/screenshots/plan_construction.png``: the recording ``plan --save-rrd`` writes (the
  mapped path, clouds, route and IPA steps per camera), served with the bundled rerun.

Needs Chromium (``apt-get install chromium``) and the test extra (websocket-client). The images
are downscaled to 1200 px wide.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tests.viewer.browser import Browser, find_chromium  # noqa: E402
from tpi_logs.ingest.run import ingest_paths  # noqa: E402
from tpi_logs.planning import run_plan  # noqa: E402
from tpi_logs.viewer import save_rrd  # noqa: E402
from tpi_logs.viewer.output import serve_command, viewer_url  # noqa: E402
from tpi_logs.viewer.review import plan_builder  # noqa: E402

OUT = ROOT / "docs" / "screenshots"
SAMPLES = ROOT / "sample_logs"
WIDTH = 1200
LOADED = (
    "(() => { if (!window._handle) return null; const s = window._handle.viewer_state();"
    " return new TextDecoder().decode(new Uint8Array(s)).includes('legend'); })()"
)


def _url(proc: subprocess.Popen, timeout: float = 180) -> str:
    lines: list[str] = []
    threading.Thread(target=lambda: lines.extend(proc.stderr), daemon=True).start()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = re.search(r"http://\S+\?url=\S+", "".join(lines))
        if found:
            return found.group(0)
        time.sleep(0.2)
    raise SystemExit(f"no viewer URL: {''.join(lines)[-500:]}")


def shoot(command: list[str], png: Path, env: dict[str, str], url: str | None = None) -> Path:
    """Run ``command`` (a web viewer server), open its URL, wait for the recording, screenshot."""
    import cv2

    proc = subprocess.Popen(command, env=env, stderr=subprocess.PIPE, text=True)
    try:
        url = url or _url(proc)
        if url.startswith("wait:"):  # the server prints no URL of ours: wait for its port
            time.sleep(5)
            url = url.removeprefix("wait:")
        with Browser(find_chromium(), size=(1600, 1000)) as browser:
            browser.open(url)
            if not browser.wait_for(LOADED, timeout=300):
                raise SystemExit(f"{url}: the recording did not load")
            time.sleep(20)  # let the frames stream in and draw
            browser.screenshot(png)
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    image = cv2.imread(str(png))
    scale = WIDTH / image.shape[1]
    small = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    cv2.imwrite(str(png), small, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    return png


def main() -> None:
    if find_chromium() is None:
        raise SystemExit("no Chromium on PATH (apt-get install chromium)")
    OUT.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, RERUN_ANALYTICS="false")
    with tempfile.TemporaryDirectory(prefix="tpi-logs-shots-") as folder:
        tmp = Path(folder)
        store = tmp / "templates.sqlite"
        ingest_paths([SAMPLES / "exp5_subj01.mcap"], store)
        run = run_plan(SAMPLES / "task_exp5_subj02.mcap", store, out_path=tmp / "planned.mcap")
        view = [sys.executable, "-m", "tpi_logs", "view", "--serve", str(run.out_path)]
        view += ["--port", "19876", "--web-port", "19090"]
        print(shoot(view, OUT / "view_planned_log.png", env))
        rrd = save_rrd(tmp / "plan.rrd", plan_builder(run))
        serve = serve_command(rrd, port=19877, web_port=19091)
        url = viewer_url(port=19877, web_port=19091)
        print(shoot(serve, OUT / "plan_construction.png", env, url=f"wait:{url}"))


if __name__ == "__main__":
    main()

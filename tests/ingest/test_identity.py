"""A template's identity covers its log and every setting that shaped it (issue 10, row 8).

The logs are the sample demonstration's first 30 frames (``short``): identity is a property of
the log and the settings, not of the log's length."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.foreign import KALIBR, STEREO, calibrations, kalibr_camchain, rig_records
from tests.ingest.conftest import Short
from tpi_logs.ingest.config import config_from_options, load_config
from tpi_logs.ingest.run import INGESTED, PRESENT, ingest_paths
from tpi_logs.store import TemplateStore


def config(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_different_config_is_a_new_template_and_the_same_one_is_present(
    short: Short, tmp_path: Path
) -> None:
    store = tmp_path / "store.sqlite"
    log = short.log
    (first,) = ingest_paths([log], store)
    assert first.status == INGESTED
    wider = load_config(config(tmp_path, "wider", "[pairing]\ntolerance_ms = 9.0\n"))
    (second,) = ingest_paths([log], store, wider)
    assert second.status == INGESTED, "a changed setting must not be 'already present'"
    assert second.id != first.id
    (again,) = ingest_paths([log], store, wider)
    assert (again.status, again.id) == (PRESENT, second.id)
    gaps = load_config(config(tmp_path, "gaps", "[markers]\nmax_gap_frames = 0\n"))
    (third,) = ingest_paths([log], store, gaps)
    assert third.status == INGESTED and third.id not in (first.id, second.id)
    with TemplateStore(store) as opened:
        assert len(opened) == 3


def test_naming_what_discovery_picks_is_no_new_setting(short: Short, tmp_path: Path) -> None:
    """Topics count as resolved: spelling out the discovered ones gives the same template."""
    store = tmp_path / "store.sqlite"
    (first,) = ingest_paths([short.log], store)
    explicit = load_config(
        config(
            tmp_path,
            "explicit",
            '[topics]\nleft = "/stereo/left/image_raw/compressed"\n'
            'right = "/stereo/right/image_raw/compressed"\n',
        )
    )
    (second,) = ingest_paths([short.log], store, explicit)
    assert (second.status, second.id) == (PRESENT, first.id)


@pytest.mark.slow
def test_calibration_files_count_by_their_contents_not_their_paths(
    short: Short, rig_log, tmp_path: Path
) -> None:
    """The same camchain moved (and with a comment added) gives the same template; one number
    edited gives a new one."""
    cals = calibrations(rig_records(short.source, STEREO))
    topics = ["/cam0/image_raw", "/cam1/image_raw"]
    text = kalibr_camchain(cals["left"], cals["right"], topics, 0.068)
    log = rig_log(KALIBR)
    store = tmp_path / "store.sqlite"

    def ingest_with(chain: Path, content: str) -> tuple[str, str]:
        chain.parent.mkdir(exist_ok=True)
        chain.write_text(content, encoding="utf-8")
        (outcome,) = ingest_paths(
            [log], store, config_from_options(None, None, None, calibration=[chain])
        )
        return outcome.status, outcome.id

    first = ingest_with(tmp_path / "a" / "camchain.yaml", text)
    assert first[0] == INGESTED
    moved = ingest_with(tmp_path / "b" / "kalibr-camchain.yaml", "# copied\n" + text)
    assert moved == (PRESENT, first[1])
    edited = text.replace("-0.068]", "-0.07]")
    assert edited != text
    changed = ingest_with(tmp_path / "a" / "camchain.yaml", edited)
    assert changed[0] == INGESTED and changed[1] != first[1]

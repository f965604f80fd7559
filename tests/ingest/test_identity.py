"""A template's identity covers its log and every setting that shaped it (issue 10, row 8)."""

from __future__ import annotations

from pathlib import Path

from tpi_logs.ingest.config import load_config
from tpi_logs.ingest.run import INGESTED, PRESENT, ingest_paths
from tpi_logs.store import TemplateStore


def config(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_different_config_is_a_new_template_and_the_same_one_is_present(
    logs: dict[str, Path], tmp_path: Path
) -> None:
    store = tmp_path / "store.sqlite"
    log = logs["mcap"]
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


def test_naming_what_discovery_picks_is_no_new_setting(
    logs: dict[str, Path], tmp_path: Path
) -> None:
    """Topics count as resolved: spelling out the discovered ones gives the same template."""
    store = tmp_path / "store.sqlite"
    (first,) = ingest_paths([logs["mcap"]], store)
    explicit = load_config(
        config(
            tmp_path,
            "explicit",
            '[topics]\nleft = "/stereo/left/image_raw/compressed"\n'
            'right = "/stereo/right/image_raw/compressed"\n',
        )
    )
    (second,) = ingest_paths([logs["mcap"]], store, explicit)
    assert (second.status, second.id) == (PRESENT, first.id)

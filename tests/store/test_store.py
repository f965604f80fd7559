"""The SQLite template store on real files: round trips, identity, lookup, removal, safety."""

from __future__ import annotations

import dataclasses
import multiprocessing
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from tests.factories import random_template
from tests.store.compare import assert_same
from tpi_logs.errors import TpiError
from tpi_logs.store import SCHEMA_VERSION, TemplateStore, default_store_path


@pytest.fixture
def store_path(tmp_path: Path) -> Path:
    return tmp_path / "nested" / "templates.sqlite"


def test_round_trip_gives_back_an_equal_template(store_path: Path) -> None:
    template = random_template(1, experiment=3, subject=7, trial=2)
    with TemplateStore(store_path) as store:
        result = store.add(template)
        assert result.created
        assert result.id == template.provenance.content_hash[:12]
        assert len(store) == 1
        back = store.get(result.id)
    assert_same(back, dataclasses.replace(template, id=result.id))
    assert back.scene.features["left"].descriptors.dtype == np.float32
    assert back.scene.features["left"].roles.dtype == np.uint8
    assert back.stamps.dtype == np.int64
    assert np.isnan(back.reprojection_error).sum() == 1
    back.path_3d[0, 0, 0] = 1.0  # loaded arrays are ordinary, writable arrays


def test_a_reopened_store_holds_the_same_template(store_path: Path) -> None:
    template = random_template(2)
    with TemplateStore(store_path) as store:
        new_id = store.add(template).id
    with TemplateStore(store_path, create=False) as store:
        assert_same(store.get(new_id), dataclasses.replace(template, id=new_id))


def test_adding_the_same_demonstration_twice_stores_it_once(store_path: Path) -> None:
    template = random_template(3)
    with TemplateStore(store_path) as store:
        first = store.add(template)
    with TemplateStore(store_path) as store:
        again = store.add(random_template(3))
        other = store.add(random_template(4))
        assert (again.id, again.created) == (first.id, False)
        assert other.created and other.id != first.id
        assert len(store) == 2


def test_lookup_by_id_prefix_and_full_hash(store_path: Path) -> None:
    shared = "abcdef012345"
    a = random_template(5, content_hash=shared + "0" * 52)
    b = random_template(6, content_hash=shared + "1" * 52)
    c = random_template(7)
    with TemplateStore(store_path) as store:
        id_a, id_b, id_c = (store.add(t).id for t in (a, b, c))
        assert id_a == shared and id_b == shared + "1"  # ids stay unique when prefixes collide
        assert store.get(id_a).provenance.content_hash == a.provenance.content_hash
        assert store.get(id_b).provenance.content_hash == b.provenance.content_hash
        assert store.get(c.provenance.content_hash[:5]).id == id_c
        assert store.get(c.provenance.content_hash.upper()).id == id_c
        with pytest.raises(TpiError, match=r"ambiguous \(abcdef012345, abcdef0123451\)"):
            store.get("abcdef")
        with pytest.raises(TpiError, match="no template with id 'ffff0000'"):
            store.get("ffff0000")
        with pytest.raises(TpiError, match="is not a template id"):
            store.get("demo%")


def test_remove_deletes_the_template_and_its_arrays(store_path: Path) -> None:
    keep, bad = random_template(8), random_template(9, experiment=2)
    with TemplateStore(store_path) as store:
        keep_id, bad_id = store.add(keep).id, store.add(bad).id
        removed = store.remove(bad_id[:8])
        assert (removed.id, removed.labels.experiment) == (bad_id, 2)
        assert [s.id for s in store.summaries()] == [keep_id]
        with pytest.raises(TpiError, match="no template with id"):
            store.get(bad_id)
        with pytest.raises(TpiError, match="no template with id"):
            store.remove(bad_id)
    with sqlite3.connect(store_path) as db:
        arrays = db.execute("SELECT count(DISTINCT template_key), count(*) FROM arrays").fetchone()
    assert arrays[0] == 1 and arrays[1] > 20
    with TemplateStore(store_path) as store:
        assert store.add(bad).created  # a removed template can be ingested again


def test_summaries_describe_templates_without_loading_them(store_path: Path) -> None:
    templates = [
        random_template(10, experiment=2, subject=1, steps=61),
        random_template(11, experiment=1, subject=2, steps=70),
        random_template(12, experiment=1, subject=1, steps=80),
    ]
    with TemplateStore(store_path) as store:
        for t in templates:
            store.add(t)
        summaries = store.summaries()
        assert [(s.labels.experiment, s.labels.subject) for s in summaries] == [
            (1, 1),
            (1, 2),
            (2, 1),
        ]
        assert [s.steps for s in summaries] == [80, 70, 61]
        first = summaries[0]
        assert first.duration == pytest.approx(79 * 0.05)
        assert first.features == {c: len(f) for c, f in templates[2].scene.features.items()}
        assert first.markers == templates[2].marker_names
        assert first.source == templates[2].provenance.source
        assert first.to_json()["experiment"] == 1
        assert [s.labels.subject for s in store.summaries(experiment=1)] == [1, 2]
        assert [t.labels.experiment for t in store.templates(experiment=2)] == [2]
        assert store.summary(first.id) == first


def test_load_all_of_75_templates_returns_each_bit_for_bit(store_path: Path) -> None:
    templates = [
        random_template(100 + i, experiment=1 + i % 5, subject=1 + i // 5) for i in range(75)
    ]
    with TemplateStore(store_path) as store:
        ids = [store.add(t).id for t in templates]
    with TemplateStore(store_path) as store:
        loaded = store.load_all()
        of_three = store.load_all(experiment=3)
    by_id = {t.id: t for t in loaded}
    assert sorted(by_id) == sorted(ids)
    for new_id, template in zip(ids, templates, strict=True):
        assert_same(by_id[new_id], dataclasses.replace(template, id=new_id))
    # one experiment: exactly its templates, in the store's order (subject, then trial)
    assert [t.id for t in of_three] == [t.id for t in loaded if t.labels.experiment == 3]
    assert [t.labels.subject for t in of_three] == list(range(1, 16))


def test_a_failed_add_leaves_nothing_behind(store_path: Path) -> None:
    good = random_template(13)
    broken = random_template(13)  # the last array written cannot be stored
    broken.reprojection_error = np.array([object()] * 3)
    with TemplateStore(store_path) as store:
        with pytest.raises(TpiError, match="reprojection_error has dtype object"):
            store.add(broken)
        assert len(store) == 0
        assert store.add(good).created
    with sqlite3.connect(store_path) as db:
        assert db.execute("SELECT count(DISTINCT template_key) FROM arrays").fetchone()[0] == 1


def test_a_content_hash_that_is_not_hex_is_refused(store_path: Path) -> None:
    with TemplateStore(store_path) as store, pytest.raises(TpiError, match=r"demo_14\.mcap"):
        store.add(random_template(14, content_hash="not-a-hash"))


def test_the_store_runs_in_wal_mode_with_its_schema_version(store_path: Path) -> None:
    with TemplateStore(store_path):
        pass
    with sqlite3.connect(store_path) as db:
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION


def test_a_file_that_is_not_a_store_is_named_and_left_alone(tmp_path: Path) -> None:
    junk = tmp_path / "notes.sqlite"
    junk.write_bytes(b"these are not the templates you are looking for\n" * 100)
    before = junk.read_bytes()
    with pytest.raises(TpiError, match=r"notes\.sqlite: not a tpi-logs template store"):
        TemplateStore(junk)
    assert junk.read_bytes() == before

    other = tmp_path / "other.sqlite"
    with sqlite3.connect(other) as db:
        db.execute("CREATE TABLE t (x)")
    with pytest.raises(TpiError, match=r"other\.sqlite: an SQLite file, but not a tpi-logs store"):
        TemplateStore(other)

    with pytest.raises(TpiError, match="is a directory"):
        TemplateStore(tmp_path)


def test_a_store_of_a_newer_schema_version_is_refused(store_path: Path) -> None:
    with TemplateStore(store_path) as store:
        store.add(random_template(15))
    with sqlite3.connect(store_path) as db:
        db.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    with pytest.raises(TpiError, match=f"schema version {SCHEMA_VERSION + 1} is newer"):
        TemplateStore(store_path)


def test_opening_a_missing_store_without_create_makes_no_file(store_path: Path) -> None:
    with pytest.raises(TpiError, match="no template store here"):
        TemplateStore(store_path, create=False)
    assert not store_path.parent.exists()


def test_default_store_path_follows_the_environment(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.delenv("TPI_LOGS_STORE", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.delenv("XDG_DATA_HOME", raising=False)
    assert default_store_path() == tmp_path / ".local/share/tpi-logs/templates.sqlite"
    monkeypatch.setenv("XDG_DATA_HOME", "relative/ignored")
    assert default_store_path() == tmp_path / ".local/share/tpi-logs/templates.sqlite"
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    assert default_store_path() == tmp_path / "data/tpi-logs/templates.sqlite"
    monkeypatch.setenv("TPI_LOGS_STORE", str(tmp_path / "mine.sqlite"))
    assert default_store_path() == tmp_path / "mine.sqlite"


def _add_in_process(path: str, seeds: list[int], barrier: object, results: object) -> None:
    barrier.wait()  # type: ignore[attr-defined]
    with TemplateStore(path) as store:
        for seed in seeds:
            result = store.add(random_template(seed))
            results.put((seed, result.id, result.created))  # type: ignore[attr-defined]


def test_concurrent_adds_into_a_new_store_neither_corrupt_nor_duplicate(store_path: Path) -> None:
    ctx = multiprocessing.get_context("fork")  # separate processes, without a fresh interpreter
    workers = 3
    barrier, results = ctx.Barrier(workers), ctx.Queue()
    seeds = [[20, 21, 30 + w] for w in range(workers)]  # 20 and 21 are added by every worker
    processes = [
        ctx.Process(target=_add_in_process, args=(str(store_path), s, barrier, results))
        for s in seeds
    ]
    for process in processes:
        process.start()
    for process in processes:
        process.join(timeout=120)
    assert [p.exitcode for p in processes] == [0] * workers
    outcomes = [results.get(timeout=10) for _ in range(3 * workers)]
    for shared in (20, 21):
        mine = [o for o in outcomes if o[0] == shared]
        assert len({o[1] for o in mine}) == 1
        assert sorted(o[2] for o in mine) == [False] * (workers - 1) + [True]
    with TemplateStore(store_path) as store:
        assert len(store) == 2 + workers
        for seed in (20, 21, 30, 31, 32):
            template = random_template(seed)
            stored = store.get(template.provenance.content_hash)
            assert_same(stored, dataclasses.replace(template, id=stored.id))
    with sqlite3.connect(store_path) as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"

"""Errors that name a file survive a worker process: a pool pickles a worker's exception back.

``LogError``/``OutputError``/``StoreError`` (and calibration files' error) took two arguments
but pickled only their message, so unpickling one in the caller failed and the pool reported
"BrokenProcessPool: a process in the process pool was terminated abruptly" instead of the
one line naming the file (seen with ``tpi-logs sample`` whose worker met an existing log).
"""

from __future__ import annotations

import pickle
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest

from tpi_logs.errors import InvalidArgumentError, LogError, OutputError, StoreError, TpiError
from tpi_logs.ingest.calibration import CalibrationFileError

ERRORS = [LogError, OutputError, StoreError, CalibrationFileError]


@pytest.mark.parametrize("cls", ERRORS, ids=lambda c: c.__name__)
def test_a_path_error_pickles_with_its_path_and_problem(cls: type) -> None:
    error = cls(Path("/data/a.mcap"), "truncated")
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is cls
    assert (str(back), Path(back.path), back.problem) == (
        str(error),
        Path("/data/a.mcap"),
        "truncated",
    )


def _fail(cls: type) -> None:
    raise cls(Path("/data/a.mcap"), "truncated")


def test_a_worker_process_error_reaches_the_caller_as_itself() -> None:
    with ProcessPoolExecutor(1) as pool:
        for cls in ERRORS:
            with pytest.raises(cls, match=r"^/data/a\.mcap: truncated$"):
                pool.submit(_fail, cls).result()


def test_the_other_errors_pickle_too() -> None:
    for error in (TpiError("m"), InvalidArgumentError("lam -1: must be >= 0", argument="lam")):
        assert str(pickle.loads(pickle.dumps(error))) == str(error)

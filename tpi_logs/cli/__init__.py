"""The ``tpi-logs`` command line: it parses arguments and calls the library, nothing more.

``app`` is the typer command tree (``app.py``); the commands register on it from ``templates.py``,
``logs.py`` (view, sample, ingest, info) and ``study.py`` (plan, evaluate, demo), with the shared
options of ``options.py``; ``run`` runs it with every error as one line (``errors.py``), and
``program`` is ``run`` as the ``tpi-logs`` script.
"""

from tpi_logs.cli import logs, study, templates  # noqa: F401 - the commands register on app
from tpi_logs.cli.app import app
from tpi_logs.cli.main import program, run

__all__ = ["app", "program", "run"]

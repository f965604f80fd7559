"""``python -m tpi_logs`` runs the command line."""

from tpi_logs.cli import program

program()

"""Find the logs under the paths a user names: MCAP files, ROS 1 bags, ROS 2 bag directories."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from tpi_logs.errors import LogError

LOG_SUFFIXES: tuple[str, ...] = (".mcap", ".bag")
UNFINISHED: str = ".bag.active"
"""What ``rosbag record`` names a bag until it closes it: left so by a crash, without an index."""


def is_log_name(path: Path) -> bool:
    """A log file's name: ``.mcap`` or ``.bag`` in any case, or an unfinished ``.bag.active``
    (listed so that its refusal says how to repair it, not skipped without a word)."""
    name = path.name.lower()
    return path.suffix.lower() in LOG_SUFFIXES or name.endswith(UNFINISHED)


def is_ros2_bag(path: Path) -> bool:
    """A ROS 2 bag is a directory holding ``metadata.yaml`` (storage sqlite3 or mcap)."""
    return path.is_dir() and (path / "metadata.yaml").is_file()


def find_logs(paths: Iterable[Path | str]) -> list[Path]:
    """Every log under ``paths``, searched recursively, sorted, each once.

    Files inside a ROS 2 bag directory belong to that bag and are not listed on their own.
    Symbolic links are followed, each folder once by its real path, so a link loop ends and a
    log reached by two routes (a link, or two named paths) is listed once, under the name it
    was first reached by. A named path that does not exist is an error; a named file that is
    not a log is one too.
    """
    found: dict[Path, Path] = {}  # real path → the path it was first reached by
    visited: set[Path] = set()
    for given in map(Path, paths):
        if not given.exists():
            raise LogError(given, "no such file or directory")
        if given.is_file():
            if is_ros2_bag(given.parent):
                raise LogError(
                    given, f"is a file of the ROS 2 bag {given.parent}; give the bag folder instead"
                )
            if not is_log_name(given):
                raise LogError(given, "not a log (expected .mcap, .bag or a ROS 2 bag folder)")
            found.setdefault(given.resolve(), given)
            continue
        for log in _walk(given, visited):
            found.setdefault(log.resolve(), log)
    return sorted(found.values())


def _walk(folder: Path, visited: set[Path]) -> Iterable[Path]:
    real = folder.resolve()
    if real in visited:
        return
    visited.add(real)
    if is_ros2_bag(folder) or any(folder.glob("*.db3")):  # a bag, or one left unfinished
        yield folder
        return
    for child in sorted(folder.iterdir()):
        if child.name.startswith("."):
            continue
        if child.is_dir():
            yield from _walk(child, visited)
        elif is_log_name(child) and child.is_file():
            yield child

"""What a metric key means: its unit, its words and how many decimals it is printed with.

One spelling for the report, the plots, the plan console and the viewer's facts tables.

Keys are ``<metric>_<basis>_<space>`` (e.g. ``apd_time_left``, ``r2_arc_3d``): metric ``apd``,
``msd`` or ``r2`` (eqs 12–14 of the paper), basis ``time`` or ``arc`` (how both paths were
resampled), space ``left``/``right`` (undistorted pixels) or ``3d`` (millimetres).
"""

from __future__ import annotations

METRIC_NAMES = {"apd": "APD", "msd": "MSD", "r2": "R²"}
METRIC_WORDS = {
    "apd": "absolute path difference (the difference of the two path lengths)",
    "msd": "mean squared difference of corresponding points",
    "r2": "correlation coefficient (the vector correlation of eq. 14, not squared)",
}
SPACE_UNITS = {"left": "px", "right": "px", "3d": "mm"}
SPACE_WORDS = {"left": "left camera", "right": "right camera", "3d": "3-D"}
BASIS_WORDS = {"time": "over time", "arc": "over arc length"}
DECIMALS = {"apd": 2, "msd": 1, "r2": 3}
"""Fixed decimals per metric, everywhere a metric is printed (report, plots, console)."""


def split_key(key: str) -> tuple[str, str, str]:
    """``apd_time_left`` → (``apd``, ``time``, ``left``); unknown parts are kept as given."""
    parts = key.split("_")
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    return key, "", ""


def unit(metric: str, space: str) -> str:
    """``px`` / ``mm`` for APD, ``px²`` / ``mm²`` for MSD, ``""`` for R² (no unit)."""
    base = SPACE_UNITS.get(space, "")
    if metric == "apd":
        return base
    if metric == "msd":
        return f"{base}²" if base else ""
    return ""


def key_unit(key: str) -> str:
    """The unit of a metric key, e.g. ``msd_time_3d`` → ``mm²``."""
    metric, _, space = split_key(key)
    return unit(metric, space)


def key_label(key: str) -> str:
    """Words for a metric key, e.g. ``msd_time_left`` → ``MSD over time, left camera (px²)``."""
    metric, basis, space = split_key(key)
    if not basis:
        return key
    text = f"{METRIC_NAMES.get(metric, metric)} {BASIS_WORDS.get(basis, basis)}, "
    text += SPACE_WORDS.get(space, space)
    u = unit(metric, space)
    return f"{text} ({u})" if u else text


def fixed(value: float | None, metric: str) -> str:
    """``value`` with the metric's fixed decimals (``–`` when missing); never an exponent."""
    if value is None or value != value:  # None or NaN
        return "–"
    return f"{value:.{DECIMALS.get(metric, 2)}f}"

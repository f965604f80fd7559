"""The compiled planner core: warp fit, warp, candidate cloud and route of a batch in one kernel.

``solve`` does for a padded batch what ``warp.fit_warps``, ``WarpBatch.apply``,
``cloud.candidate_cloud`` and ``route.route`` (method ``"dp"``) do one numpy call at a time,
with the same formulas in the same order: the routes are the same and the warped paths agree to
rounding. It handles regular warps only: an item whose template control points are duplicates
or affinely dependent, or nearly so (a normalised pair distance below 1e-6, or a lower bound on
the smallest singular value relative to the largest below 1e-6: far above the 1e-9 at which
``fit_warps`` switches to its fallbacks), or whose warped path is not finite or too large for
the grid, is flagged, and the caller plans it on the numpy path, which gives the documented
fallbacks and errors.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from functools import partial

import numpy as np

from tpi_logs.imitation import kernels
from tpi_logs.imitation.cloud import box_half, box_offsets
from tpi_logs.imitation.displacement import BLEND_RATE, BLEND_WIDTH
from tpi_logs.imitation.route import _fortran

_SPLIT_STEPS = 20_000  # path steps (items × P × markers) from which a batch takes two threads
_CHUNK_STEPS = 5_000  # the fewest path steps a thread takes at a time

FIELDS = (
    "centre",
    "scale",
    "control",
    "weights",
    "affine",
    "energy",
    "mapped",
    "base",
    "valid",
    "path",
    "cost",
    "ok",
    "correction",
    "taut",
    "taut_cost",
)


def solve(
    paths: np.ndarray,
    lengths: np.ndarray,
    sources: np.ndarray,
    targets: np.ndarray,
    counts: np.ndarray,
    shifts: np.ndarray,
    shift_of: np.ndarray,
    starts: np.ndarray,
    lam: float,
    linear: bool,
    radius: float,
    grid: float,
    *,
    blend_of: np.ndarray | None = None,
    path_of: np.ndarray | None = None,
    template_of: np.ndarray | None = None,
    taut: bool = False,
    compiled: bool = True,
    meanwhile: Callable[[Solution], None] | None = None,
) -> Solution:
    """Plan a padded batch with the ``"dp"`` route.

    Parameters
    ----------
    paths : ndarray, shape (u, P, m, d)
        Template paths, padded past their items' ``lengths`` (n,) (int64) with anything finite:
        item b's is ``paths[path_of[b]]`` (u = n without ``path_of``).
    sources, targets : ndarray, shape (n, K, d)
        Control points; the first ``counts[b]`` (int64) rows are item b's, the rest 0.
    shifts : ndarray, shape (s, P, m, d)
        Shifts (IPA's spread, the blend correction), added to item b's warped path when
        ``shift_of[b]`` (int64) >= 0.
    starts : ndarray, shape (n, m, d)
        Route starts; rows with a NaN take the warped first point.
    lam, linear, radius, grid
        λ >= 0, the -r kernel (else r² log r), cloud radius and grid (checked by the caller).
    blend_of : ndarray, shape (n,), optional
        1 where the kernel computes item b's ``"blend"`` correction
        (``displacement.blend_correction`` of its warp) and adds it to the warped path before any
        shift.
    path_of : ndarray, shape (n,), optional
        Each item's row of ``paths`` (int64; default: its own, b).
    template_of : ndarray, shape (n,), optional
        Consecutive items with the same value >= 0 have the same template path, template
        control points and length (the caller's promise): the kernel does their template's
        work once (the same numbers). Default: every item its own.
    taut : bool
        Also the routes' taut paths (``route.taut``, each route's last real point held at the
        point of its cell nearest its warped end, as ``batch._taut_padded``) and their energies
        (summed in step order).
    compiled : bool
        Run the numba kernel (else its plain-Python twin, slow but giving the same bits, for
        when the kernel is not compiled yet).
    meanwhile : callable, optional
        Called with the ``Solution`` in the calling thread while a second thread may still be
        planning the batch (after the kernel when there is none): it may make views of the
        solution's arrays but must not read them.

    Returns
    -------
    Solution
        A mapping with keys ``FIELDS``: the warps (``centre`` (n, d), ``scale`` (n,),
        ``control``/``weights`` (n, K, d), ``affine`` (n, d+1, d), ``energy`` (n,)), the warped
        paths ``mapped`` (n, P, m, d), the clouds ``base`` (n, m, P, d) and ``valid``
        (n, m, P, S**d), the routes ``path`` (n, P, m, d) and ``cost`` (n, m), and ``ok`` (n,):
        False for the items left to the numpy path (their other entries are meaningless), and
        ``correction`` (n, P, m, d), the blend corrections computed (0 elsewhere); with
        ``taut``, ``taut`` (n, P, m, d) and ``taut_cost`` (n, m) (0 without).
    """
    n, (P, m, d) = len(lengths), paths.shape[1:]
    K = sources.shape[1]
    half = box_half(radius, grid)
    offsets = box_offsets(half, d)
    out = (
        np.zeros((n, 2 * d + 3 + (2 * K + d) * d + 2 * m)),
        np.zeros((4, n, P, m, d)),
        np.zeros((n, m, P, d), np.int64),
        np.zeros((n, m, P, len(offsets)), bool),
    )
    args = (
        _contiguous(paths, np.float64),
        _contiguous(np.arange(n) if path_of is None else path_of, np.int64),
        _contiguous(lengths, np.int64),
        _contiguous(sources, np.float64),
        _contiguous(targets, np.float64),
        _contiguous(counts, np.int64),
        _contiguous(shifts, np.float64),
        _contiguous(shift_of, np.int64),
        _contiguous(starts, np.float64),
        float(lam),
        bool(linear),
        float((radius / grid) ** 2 * (1 + 1e-12)),
        float(grid),
        float(grid**2),
        offsets,
        _fortran(half, d),
        _contiguous(np.zeros(n, np.int64) if blend_of is None else blend_of, np.int64),
        float(BLEND_RATE),
        float(BLEND_WIDTH),
        _contiguous(np.full(n, -1, np.int64) if template_of is None else template_of, np.int64),
        bool(taut),
    )
    solution = Solution(*out, counts, sources.shape[1])
    after = None if meanwhile is None else partial(meanwhile, solution)
    if not compiled:
        kernels.python_twin().plan_kernel(*out, 0, n, *args)
    elif n * P * m < _SPLIT_STEPS or _cores() < 2:
        kernels.plan_kernel(*out, 0, n, *args)
    else:
        chunk = max(1, _CHUNK_STEPS // max(1, P * m))
        _on_two_threads(kernels.plan_kernel, out, args, n, chunk, after)
        return solution
    if after is not None:
        after()
    return solution


class Solution:
    """``solve``'s result: a read-only mapping of ``FIELDS`` to arrays, each made (as a view of
    the kernel's few packed arrays) when it is first asked for."""

    def __init__(
        self,
        reals: np.ndarray,
        tracks: np.ndarray,
        base: np.ndarray,
        valid: np.ndarray,
        counts: np.ndarray,
        K: int,
    ) -> None:
        self.reals, self.tracks, self.base, self.valid = reals, tracks, base, valid
        self.counts = counts  # (n,) control points per item
        self.shape = (len(reals), K, *tracks.shape[3:])  # n, K, m, d
        self.made: dict[str, np.ndarray] = {}

    def __getitem__(self, name: str) -> np.ndarray:
        made = self.made.get(name)
        if made is None:
            made = self.made[name] = self._make(name)
        return made

    def __iter__(self):
        return iter(FIELDS)

    def __len__(self) -> int:
        return len(FIELDS)

    def keys(self) -> tuple[str, ...]:
        return FIELDS

    def _make(self, name: str) -> np.ndarray:
        if name in _TRACKS:
            return self.tracks[_TRACKS[name]]
        if name in ("base", "valid"):
            return getattr(self, name)
        n, K, m, d = self.shape
        sizes = {
            "centre": (d,),
            "scale": (),
            "control": (K, d),
            "weights": (K, d),
            "affine": (d + 1, d),
            "energy": (),
            "cost": (m,),
            "taut_cost": (m,),
            "ok": (),
        }
        at = 0
        for key, shape in sizes.items():
            size = int(np.prod(shape, dtype=np.int64))
            if key == name:
                part = self.reals[:, at : at + size].reshape(n, *shape)
                return part > 0.5 if name == "ok" else part
            at += size
        raise KeyError(name)


_TRACKS = {"mapped": 0, "path": 1, "correction": 2, "taut": 3}


def _cores() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _on_two_threads(kernel, out: tuple, args: tuple, n: int, chunk: int, after=None) -> None:
    """Run ``kernel`` on the n items of the batch on two threads: one started for it, and the
    calling thread once it has called ``after`` (the kernel releases the GIL). They take
    consecutive ranges of items as they come free, each a third of what is left but at least
    ``chunk`` items, so that both end together however the machine shares its cores. The
    thread is joined before returning, so no thread outlives the call: a process that forks
    later (``evaluate``'s workers) forks no half-finished work."""
    taken = [0]
    lock = threading.Lock()
    failed: list[BaseException | None] = []  # None: the calling thread failed

    def plan() -> None:
        while not failed:
            with lock:
                lo = taken[0]
                hi = taken[0] = min(n, lo + max(chunk, (n - lo) // 3))
            if lo >= n:
                return
            kernel(*out, lo, hi, *args)

    def second() -> None:
        try:
            plan()
        except BaseException as error:  # re-raised in the caller
            failed.append(error)

    thread = threading.Thread(target=second, name="tpi_logs.plan", daemon=True)
    thread.start()
    try:
        if after is not None:
            after()
        plan()
    except BaseException:
        failed.append(None)  # the other thread stops after its current range
        raise
    finally:
        thread.join()
    if failed:
        raise failed[0]


def _contiguous(array: np.ndarray, dtype: type) -> np.ndarray:
    """``array`` itself when it is already C-contiguous of ``dtype``, else such a copy."""
    if array.dtype == dtype and array.flags.c_contiguous:
        return array
    return np.ascontiguousarray(array, dtype)

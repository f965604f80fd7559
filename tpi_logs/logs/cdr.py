"""CDR bytes built straight from numpy arrays, for messages too large to build as objects.

A plan's overlays hold thousands of points per message; a typestore object per point costs far
more than the arithmetic that made it. :class:`CdrBuilder` writes the little-endian CDR that
rosbags' ``serialize_cdr`` writes (the encapsulation header ``00 01 00 00``, every primitive
aligned to its size from the start of the payload, zero padding, a ``uint32`` count before each
sequence), with a sequence of float64 structs (``Point2``, ``Point``, ``Color``) taken as one
``(n, k)`` array. Fields are written in the order of the type's definition; the result is the
same bytes as rosbags' (``tests/logs/test_cdr.py`` holds it to that).
"""

from __future__ import annotations

import struct

import numpy as np

__all__ = ["CdrBuilder", "float64_bytes"]

_HEADER = b"\x00\x01\x00\x00"  # CDR little endian, no options
_ZEROS = bytes(8)
_U32 = struct.Struct("<I")
_I32 = struct.Struct("<i")
_F64 = struct.Struct("<d")


class CdrBuilder:
    """Append the fields of one message, in definition order; :meth:`data` gives its CDR bytes.

    Alignment is kept relative to the payload (after the 4-byte header), as CDR wants.
    """

    __slots__ = ("_buf",)

    def __init__(self) -> None:
        self._buf = bytearray(_HEADER)

    def _align(self, size: int) -> None:
        pad = -(len(self._buf) - 4) % size
        if pad:
            self._buf += _ZEROS[:pad]

    def uint8(self, value: int) -> CdrBuilder:
        """A ``uint8``, ``byte``, ``char`` or ``bool`` (0/1)."""
        self._buf.append(int(value))
        return self

    def uint32(self, value: int) -> CdrBuilder:
        self._align(4)
        self._buf += _U32.pack(value)
        return self

    def int32(self, value: int) -> CdrBuilder:
        self._align(4)
        self._buf += _I32.pack(value)
        return self

    def float64(self, value: float) -> CdrBuilder:
        self._align(8)
        self._buf += _F64.pack(value)
        return self

    def float64s(self, values: bytes) -> CdrBuilder:
        """Consecutive float64 fields (e.g. a ``Color``) given as their little-endian bytes."""
        self._align(8)
        self._buf += values
        return self

    def time(self, stamp_ns: int) -> CdrBuilder:
        """A ``builtin_interfaces/msg/Time`` of a stamp in nanoseconds."""
        sec, nanosec = divmod(int(stamp_ns), 10**9)
        return self.int32(sec).uint32(nanosec)

    def string(self, text: str) -> CdrBuilder:
        data = text.encode()
        self.uint32(len(data) + 1)
        self._buf += data
        self._buf.append(0)
        return self

    def strings(self, texts: list[str] | tuple[str, ...]) -> CdrBuilder:
        """A ``string[]`` sequence."""
        self.uint32(len(texts))
        for text in texts:
            self.string(text)
        return self

    def count(self, n: int) -> CdrBuilder:
        """The length of a sequence whose items follow (written by the caller)."""
        return self.uint32(n)

    def structs(self, rows: np.ndarray) -> CdrBuilder:
        """A sequence of structs of float64 fields only, ``(n, k)``: count, then the rows."""
        rows = np.ascontiguousarray(rows, dtype="<f8")
        self.uint32(len(rows))
        if len(rows):
            self._align(8)
            self._buf += rows.tobytes()
        return self

    def bools(self, values: np.ndarray) -> CdrBuilder:
        """A ``bool[]`` (or ``uint8[]``) sequence."""
        values = np.asarray(values)
        self.uint32(len(values))
        self._buf += values.astype(np.uint8).tobytes()
        return self

    def data(self) -> bytes:
        """The message's CDR bytes, header included."""
        return bytes(self._buf)


def float64_bytes(*values: float) -> bytes:
    """Little-endian bytes of float64 values, for :meth:`CdrBuilder.float64s`."""
    return struct.pack(f"<{len(values)}d", *values)

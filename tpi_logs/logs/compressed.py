"""``CompressedImage`` data → RGB: JPEG and PNG, size-checked from the header before decoding.

A frame is decoded only after its header's width and height are within the configured maximum,
so a tiny file that declares a huge image costs nothing. JPEG is decoded strictly (libjpeg-turbo
through simplejpeg): a warning such as "Corrupt JPEG data: premature end of data segment",
which OpenCV would print and then return a damaged frame for, is a frame error here. PNG carries
a CRC per chunk and an Adler-32 of its pixels, which libpng checks (a mismatch is a failure).
"""

from __future__ import annotations

import cv2
import numpy as np
import simplejpeg

from tpi_logs.errors import LogError

MAX_IMAGE_SIZE: tuple[int, int] = (8192, 8192)
"""Default largest ``(width, height)`` of a frame ingest decodes."""

JPEG_MAGIC = b"\xff\xd8\xff"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def image_size(data: bytes, where: str) -> tuple[int, int]:
    """``(width, height)`` from a JPEG or PNG header, without decoding the pixels."""
    if data.startswith(PNG_MAGIC):
        if len(data) < 24 or data[12:16] != b"IHDR":
            raise LogError(where, "PNG image without an IHDR header (corrupt frame)")
        return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    if data.startswith(JPEG_MAGIC):
        try:
            height, width, _, _ = simplejpeg.decode_jpeg_header(data)
        except ValueError as exc:
            raise LogError(where, f"corrupt JPEG header ({exc})") from None
        return int(width), int(height)
    raise LogError(where, "compressed image is neither JPEG nor PNG")


def check_size(width: int, height: int, max_size: tuple[int, int], where: str) -> None:
    """Refuse a frame of no pixels, or one larger than ``max_size`` ``(width, height)``."""
    if width <= 0 or height <= 0:
        raise LogError(where, f"image of {width}x{height} pixels")
    if width > max_size[0] or height > max_size[1]:
        raise LogError(
            where,
            f"{width}x{height} image is larger than the maximum {max_size[0]}x{max_size[1]} "
            "(raise [images] max_size in the ingest config to read it)",
        )


def decode_rgb(data: bytes, where: str, max_size: tuple[int, int] = MAX_IMAGE_SIZE) -> np.ndarray:
    """A JPEG or PNG frame as RGB (H, W, 3) uint8; a damaged frame is a ``LogError``."""
    if not data:
        raise LogError(where, "empty compressed image")
    width, height = image_size(data, where)
    check_size(width, height, max_size, where)
    if data.startswith(JPEG_MAGIC):
        try:
            rgb = simplejpeg.decode_jpeg(data, colorspace="RGB", strict=True)
        except ValueError as exc:
            raise LogError(where, f"corrupt JPEG frame ({exc})") from None
    else:
        bgr = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
        if bgr is None:
            raise LogError(where, "corrupt PNG frame (it fails to decode)")
        rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    if rgb.shape[:2] != (height, width):
        got = f"{rgb.shape[1]}x{rgb.shape[0]}"
        raise LogError(where, f"frame decodes to {got}, its header says {width}x{height}")
    return rgb

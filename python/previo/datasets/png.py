"""PNG images read as OpenCV's `cv2.imread(path, cv2.IMREAD_UNCHANGED)` reads them, faster for grayscale.

EuRoC's and TUM-VI's cameras store 8- or 16-bit grayscale PNGs, barely compressed: most of a libpng decode is
then its byte-serial reversal of the row filters. This reader parses the chunks, inflates the image data with
zlib and reverses the filters in the compiled core (previo/image/png_rows.h), with the same array as
OpenCV's (2-D uint8, or native-endian uint16 for 16-bit). Every other kind of PNG (colour, palette, fewer
than 8 bits, interlaced, transparency, unknown chunks, other formats under a .png name) goes to OpenCV
(docs/datasets.md, "Images").

Malformed files raise DatasetError naming the file and what is wrong. The chunks' CRCs are checked, but for
the image data's, whose integrity zlib checks with the stream's Adler-32 over the inflated bytes."""

from __future__ import annotations

import os
import struct
import zlib
from typing import NamedTuple

import numpy as np

from previo import _core
from previo.datasets.errors import DatasetError

SIGNATURE = b"\x89PNG\r\n\x1a\n"
# Ancillary chunks that OpenCV's unchanged read ignores: they leave the samples as stored.
_IGNORED = {b"tEXt", b"zTXt", b"iTXt", b"tIME", b"pHYs", b"gAMA", b"cHRM", b"sRGB", b"iCCP", b"sBIT", b"bKGD"}
_MAX_SIDE = 1 << 16  # larger images (beyond any camera's) go to OpenCV, which has its own limits


def read_image(path: str | os.PathLike, what: str = "image") -> np.ndarray:
    """The image in the file `path` as cv2.imread(path, cv2.IMREAD_UNCHANGED) gives it, grayscale PNGs
    decoded here. Raises DatasetError "<what> could not be decoded: <why>" naming the file."""
    path = os.fspath(path)
    if path.lower().endswith(".png"):
        try:
            with open(path, "rb") as f:
                data = f.read()
        except OSError as e:
            raise DatasetError(path, f"{what} could not be read: {e.strerror or e}") from None
        image = decode_gray_png(data, path, what)
        if image is not None:
            return image
    import cv2

    image = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if image is None:
        raise DatasetError(path, f"{what} could not be decoded (OpenCV)")
    return image


class PngChunks(NamedTuple):
    header: tuple[int, ...]  # IHDR: width, height, bit depth, colour type, compression, filter, interlace
    idat: list[memoryview]  # the image data chunks, in order
    complete: bool  # False: a chunk that this reader does not know came first, and the parse stopped there


def read_chunks(data: bytes, path: str = "<bytes>", what: str = "image") -> PngChunks | None:
    """The IHDR fields and the image data chunks of the PNG `data` (None: not a PNG), the chunk structure
    and every CRC but the image data's checked. Raises DatasetError "<what> could not be decoded: <why>"."""
    if not data.startswith(SIGNATURE):
        return None
    view = memoryview(data)
    pos, header, idat = len(SIGNATURE), None, []
    while True:
        if pos + 12 > len(data):
            raise _bad(path, what, f"truncated: the chunk at byte {pos} is cut off (no IEND chunk)")
        length, kind = struct.unpack_from(">I4s", data, pos)
        name = kind.decode("latin-1")
        end = pos + 12 + length
        if length > 0x7FFFFFFF or end > len(data):
            raise _bad(path, what, f"truncated: chunk '{name}' at byte {pos} needs {length} bytes of data")
        body = view[pos + 8 : pos + 8 + length]
        if kind != b"IDAT":
            (crc,) = struct.unpack_from(">I", data, pos + 8 + length)
            if zlib.crc32(body, zlib.crc32(kind)) != crc:
                raise _bad(path, what, f"chunk '{name}' at byte {pos} fails its CRC check")
        if header is None and kind != b"IHDR":
            raise _bad(path, what, f"the first chunk is '{name}', not IHDR")
        if kind == b"IHDR":
            if length != 13 or header is not None:
                raise _bad(path, what, f"IHDR chunk at byte {pos}: one of 13 bytes expected")
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND" or kind not in _IGNORED:
            assert header is not None  # IHDR came first
            return PngChunks(header, idat, kind == b"IEND")
        pos = end


def _bad(path: str, what: str, why: str) -> DatasetError:
    return DatasetError(path, f"{what} could not be decoded: {why}")


def decode_gray_png(data: bytes, path: str = "<bytes>", what: str = "image") -> np.ndarray | None:
    """The grayscale image in the PNG `data`, or None when it is another kind of PNG (for OpenCV)."""

    def bad(why: str) -> DatasetError:
        return _bad(path, what, why)

    chunks = read_chunks(data, path, what)
    if chunks is None or not chunks.complete:
        return None  # not a PNG inside (a mislabelled JPEG, say), or a chunk beyond ours: OpenCV reads it
    header, idat = chunks.header, chunks.idat
    width, height, depth, colour, compression, filtering, interlace = header
    if width == 0 or height == 0 or compression != 0 or filtering != 0 or interlace > 1:
        raise bad(
            f"IHDR: width {width}, height {height}, compression {compression}, filter method {filtering}, "
            f"interlace {interlace} (PNG defines width, height >= 1 and methods 0, interlace 0 or 1)",
        )
    if colour != 0 or depth not in (8, 16) or interlace or width > _MAX_SIDE or height > _MAX_SIDE:
        return None
    if not idat:
        raise bad("no IDAT chunk: the file holds no image data")
    bpp = depth // 8
    size = height * (width * bpp + 1)
    beyond = b""
    try:  # at most one byte beyond the header's size is inflated: a stream that inflates to more is no bomb
        inflate = zlib.decompressobj()
        filtered = inflate.decompress(b"".join(idat), size + 1)
        if len(filtered) == size and not inflate.eof:  # the stream's end, where zlib checks its Adler-32
            beyond = inflate.decompress(inflate.unconsumed_tail, 1)
    except zlib.error as e:
        raise bad(f"image data cannot be inflated (zlib: {e})") from None
    if len(filtered) != size or beyond:
        return None  # not the size its header gives: what libpng makes of it is OpenCV's answer
    if not inflate.eof:
        raise bad("image data ends before its zlib stream does (truncated or damaged IDAT)")
    try:
        rows = _core.png_unfilter(filtered, height, width * bpp, bpp)
    except ValueError as e:
        raise bad(f"{e} ({width} x {height}, {depth}-bit gray)") from None
    return rows if bpp == 1 else rows.view(">u2").astype(np.uint16)

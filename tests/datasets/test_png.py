"""previo's PNG reader gives OpenCV's array (cv2.imread, IMREAD_UNCHANGED) bit for bit, on the real EuRoC
images and on written ones with every row filter; other PNGs go to OpenCV; malformed ones raise
DatasetError naming the file (docs/datasets.md, "Images")."""

from __future__ import annotations

import struct
import zlib

import cv2
import numpy as np
import pytest

from previo.datasets.errors import DatasetError
from previo.datasets.png import decode_gray_png, read_image


def _chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def _filter_rows(img: np.ndarray, types: list[int]) -> bytes:
    """PNG's forward filters (section 9.2) on the image's bytes, row y with filter types[y % len]."""
    bpp = img.dtype.itemsize
    rows = img.astype(img.dtype.newbyteorder(">")).view(np.uint8).reshape(img.shape[0], -1).astype(np.int32)
    out = []
    for y, x in enumerate(rows):
        up = rows[y - 1] if y else np.zeros_like(x)
        a = np.concatenate([np.zeros(bpp, np.int32), x[:-bpp]])
        c = np.concatenate([np.zeros(bpp, np.int32), up[:-bpp]])
        t = types[y % len(types)]
        if t == 4:
            p = a + up - c
            pa, pb, pc = np.abs(p - a), np.abs(p - up), np.abs(p - c)
            pred = np.where((pa <= pb) & (pa <= pc), a, np.where(pb <= pc, up, c))
        else:
            pred = [np.zeros_like(x), a, up, (a + up) // 2][t]
        out.append(bytes([t]) + ((x - pred) & 0xFF).astype(np.uint8).tobytes())
    return b"".join(out)


def _png(img: np.ndarray, types=(0, 1, 2, 3, 4), idat_size=997, extra=(), colour=0, interlace=0) -> bytes:
    h, w = img.shape[:2]
    header = struct.pack(">IIBBBBB", w, h, 8 * img.dtype.itemsize, colour, 0, 0, interlace)
    data = zlib.compress(_filter_rows(img, list(types)), 6)
    idats = [_chunk(b"IDAT", data[i:i + idat_size]) for i in range(0, len(data), idat_size)]
    extras = [_chunk(k, b) for k, b in extra]
    return b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", header) + b"".join(extras) + b"".join(idats) + _chunk(b"IEND", b"")


def _same_as_opencv(path) -> np.ndarray:
    ours, theirs = read_image(path), cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert ours.dtype == theirs.dtype and ours.shape == theirs.shape
    np.testing.assert_array_equal(ours, theirs)
    return ours


def test_real_euroc_images_equal_opencv(shared_data):
    files = sorted((shared_data / "euroc").glob("*/mav0/cam*/data/*.png"))
    assert len(files) >= 20
    for f in files:
        assert decode_gray_png(f.read_bytes(), str(f)) is not None  # the fast path, not OpenCV's
        _same_as_opencv(f)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
@pytest.mark.parametrize("width", [1, 7, 752])
def test_every_filter_type_as_written(tmp_path, dtype, width):
    rng = np.random.default_rng(width)
    top = np.iinfo(dtype).max
    smooth = np.cumsum(rng.integers(-3, 4, (40, width)), axis=1) % (top + 1)
    img = np.where(rng.random((40, width)) < 0.1, rng.integers(0, top + 1, (40, width)), smooth).astype(dtype)
    for types in [(0,), (1,), (2,), (3,), (4,), (4, 3, 1, 0, 2)]:
        path = tmp_path / f"f{''.join(map(str, types))}.png"
        path.write_bytes(_png(img, types, extra=[(b"tEXt", b"Comment\0previo")]))
        np.testing.assert_array_equal(_same_as_opencv(path), img)


@pytest.mark.parametrize("level", [0, 1, 9])
def test_opencv_written_images_equal_opencv(tmp_path, level):
    rng = np.random.default_rng(level)
    img8 = cv2.GaussianBlur(rng.integers(0, 256, (480, 752), dtype=np.uint8), (5, 5), 1.5)
    for name, img in [("u8", img8), ("u16", img8.astype(np.uint16) * 257 + 3)]:
        path = tmp_path / f"{name}.png"
        assert cv2.imwrite(str(path), img, [cv2.IMWRITE_PNG_COMPRESSION, level])
        np.testing.assert_array_equal(_same_as_opencv(path), img)


def test_other_pngs_go_to_opencv(tmp_path):
    rng = np.random.default_rng(1)
    colour = rng.integers(0, 256, (12, 9, 3), dtype=np.uint8)
    assert cv2.imwrite(str(tmp_path / "bgr.png"), colour)
    np.testing.assert_array_equal(_same_as_opencv(tmp_path / "bgr.png"), colour)
    gray = rng.integers(0, 256, (12, 9), dtype=np.uint8)
    # Transparency, an unknown chunk, Adam7 interlacing, a JPEG under a .png name: not the fast path.
    for extra, interlace in [([(b"tRNS", b"\0\7")], 0), ([(b"prVo", b"x")], 0), ((), 1)]:
        assert decode_gray_png(_png(gray, extra=extra, interlace=interlace)) is None
    ok, jpeg = cv2.imencode(".jpg", gray)
    assert ok and decode_gray_png(jpeg.tobytes()) is None
    (tmp_path / "jpeg.png").write_bytes(jpeg.tobytes())
    _same_as_opencv(tmp_path / "jpeg.png")


def _bad(tmp_path, data: bytes, match: str):
    path = tmp_path / "bad.png"
    path.write_bytes(data)
    with pytest.raises(DatasetError, match=match) as e:
        read_image(path, what="image of frame 3")
    assert str(path) in str(e.value) and "image of frame 3 could not be decoded" in str(e.value)


def test_malformed_pngs_name_the_file_and_the_fault(tmp_path):
    img = np.random.default_rng(2).integers(0, 256, (30, 40), dtype=np.uint8)
    good = _png(img)
    _bad(tmp_path, good[: len(good) // 2], "truncated")
    _bad(tmp_path, good[:-12], "no IEND")
    hurt = bytearray(good)
    hurt[20] ^= 1  # a byte of IHDR's width
    _bad(tmp_path, bytes(hurt), "IHDR.*CRC")
    idat = good.index(b"IDAT") + 40
    hurt = bytearray(good)
    hurt[idat] ^= 0x55
    _bad(tmp_path, bytes(hurt), "cannot be inflated")
    filtered = bytearray(_filter_rows(img, [1]))
    filtered[5 * 41] = 7  # row 5's filter type
    header = struct.pack(">IIBBBBB", 40, 30, 8, 0, 0, 0, 0)
    body = _chunk(b"IHDR", header) + _chunk(b"IDAT", zlib.compress(bytes(filtered))) + _chunk(b"IEND", b"")
    _bad(tmp_path, b"\x89PNG\r\n\x1a\n" + body, "row 5 has filter type 7")
    zero = _chunk(b"IHDR", struct.pack(">IIBBBBB", 0, 30, 8, 0, 0, 0, 0)) + _chunk(b"IEND", b"")
    _bad(tmp_path, b"\x89PNG\r\n\x1a\n" + zero, "width 0")
    no_data = _chunk(b"IHDR", header) + _chunk(b"IEND", b"")
    _bad(tmp_path, b"\x89PNG\r\n\x1a\n" + no_data, "no IDAT")
    _bad(tmp_path, b"not a png", r"\(OpenCV\)")


def test_image_data_of_another_size_goes_to_opencv_and_a_cut_stream_is_an_error(tmp_path):
    img = np.random.default_rng(3).integers(0, 256, (20, 16), dtype=np.uint8)
    header = _chunk(b"IHDR", struct.pack(">IIBBBBB", 16, 20, 8, 0, 0, 0, 0))

    def png(stream: bytes) -> bytes:
        return b"\x89PNG\r\n\x1a\n" + header + _chunk(b"IDAT", stream) + _chunk(b"IEND", b"")

    filtered = _filter_rows(img, [4])
    # A stream that inflates to more than the header gives (a bomb's shape) or to less: OpenCV decides,
    # and a stream without its end (no Adler-32) is an error here.
    assert decode_gray_png(png(zlib.compress(filtered + bytes(10**6)))) is None
    assert decode_gray_png(png(zlib.compress(filtered[:-1]))) is None
    _bad(tmp_path, png(zlib.compress(filtered)[:-4]), "ends before its zlib stream")
    np.testing.assert_array_equal(decode_gray_png(png(zlib.compress(filtered))), img)


def test_damaged_files_give_an_error_or_opencv_never_another_exception(shared_data):
    """Random byte flips, cuts and insertions in a real EuRoC frame and in a small written one (seeded):
    each read ends in DatasetError, the hand-over to OpenCV (None) or an image, never anything else."""
    import random

    real = min((shared_data / "euroc").glob("*/mav0/cam0/data/*.png")).read_bytes()
    small = _png(np.random.default_rng(4).integers(0, 256, (24, 40), dtype=np.uint8))
    rng = random.Random(11)
    outcomes = {"error": 0, "opencv": 0, "image": 0}
    for n in range(400):
        data = bytearray(real if n % 4 == 0 else small)
        for _ in range(rng.randint(1, 6)):
            i, op = rng.randrange(len(data)), rng.random()
            if op < 0.6:
                data[i] = rng.randrange(256)
            elif op < 0.8:
                del data[i:i + rng.randint(1, 300)]
            else:
                data[i:i] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 40)))
        try:
            image = decode_gray_png(bytes(data), "damaged.png")
        except DatasetError as e:
            assert str(e).startswith("damaged.png:")
            outcomes["error"] += 1
            continue
        outcomes["opencv" if image is None else "image"] += 1
    assert outcomes["error"] > 300  # most damage is found (CRCs, zlib's Adler-32, the chunk structure)

"""CPU per PNG of the ways to decode a camera frame (docs/measurements/frontend_speed.md, Decoding).

    python bench/bench_png_decode.py [FOLDER] [--rounds 3]   (default: cam0/data of the EuRoC-texture
                                                              figure-eight of bench_pipeline.py --reobserve)
    python bench/bench_png_decode.py --gray16 smooth|noisy   40 16-bit 512 x 512 images written by
                                                              cv2.imwrite (TUM-VI's kind) in a temporary folder:
                                                              blurred noise, plus 6 bits of white noise if noisy

Readers: previo's (previo.datasets.png.read_image: what Frames.image does), cv2.imread as stored
(IMREAD_UNCHANGED, the reference) and as 8-bit gray (IMREAD_GRAYSCALE), cv2.imdecode of the file's bytes (and
reading the bytes alone), and, where they are installed (none is a dependency of previo), pyspng, imagecodecs
(its libpng and libspng decoders) and Pillow. Each reader's pixels are first compared with cv2.imread's, bit
for bit, on every file; then the rounds run every reader over all files in turn, and the table gives per
reader the least round's process CPU per image and its ratio to cv2.imread. Also: how the files are stored
(zlib header, row filters).
"""

from __future__ import annotations

import argparse
import glob
import os
import tempfile
import time
import zlib
from collections import Counter

import cv2
import numpy as np
from previo.datasets.png import read_chunks, read_image

CACHE = os.environ.get("PREVIO_RENDER_CACHE", "/tmp/previo_render_cache")
DEFAULT = os.path.join(CACHE, "figure-eight_30_0_euroc-texture_euroc-png", "mav0", "cam0", "data")
FILTERS = ("none", "sub", "up", "average", "paeth")


def read_bytes(path: str) -> bytes:
    with open(path, "rb") as f:
        return f.read()


def readers() -> dict:
    out = {"previo read_image": read_image,
           "cv2.imread unchanged": lambda p: cv2.imread(p, cv2.IMREAD_UNCHANGED),
           "cv2.imread grayscale": lambda p: cv2.imread(p, cv2.IMREAD_GRAYSCALE),
           "read + cv2.imdecode": lambda p: cv2.imdecode(np.frombuffer(read_bytes(p), np.uint8), cv2.IMREAD_UNCHANGED),
           "read alone": read_bytes}
    try:
        import pyspng

        out["read + pyspng"] = lambda p: pyspng.load(read_bytes(p))
    except ImportError:
        pass
    try:
        import imagecodecs

        out["read + imagecodecs libpng"] = lambda p: imagecodecs.png_decode(read_bytes(p))
        if imagecodecs.SPNG.available:
            out["read + imagecodecs libspng"] = lambda p: imagecodecs.spng_decode(read_bytes(p))
    except ImportError:
        pass
    try:
        from PIL import Image

        out["Pillow"] = lambda p: np.asarray(Image.open(p))
    except ImportError:
        pass
    return out


def storage(path: str) -> str:
    """zlib header and the share of each row filter of one PNG (8-bit, one channel or more)."""
    chunks = read_chunks(read_bytes(path), path)
    assert chunks is not None and chunks.complete, f"{path}: not a PNG of the chunks previo knows"
    w, h, depth, color = chunks.header[:4]
    idat = b"".join(chunks.idat)
    channels = {0: 1, 2: 3, 4: 2, 6: 4}.get(color, 1)
    raw = zlib.decompress(idat)
    row = 1 + w * channels * depth // 8
    counts = Counter(raw[r * row] for r in range(h))
    filters = ", ".join(f"{FILTERS[k]} {100 * v / h:.0f} %" for k, v in sorted(counts.items()))
    return f"{w}x{h}, {depth}-bit, color type {color}, zlib header {idat[:2].hex()}, row filters: {filters}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("folder", nargs="?", default=DEFAULT)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--gray16", choices=("smooth", "noisy"), help="16-bit 512 x 512 images instead of FOLDER")
    args = ap.parse_args()
    if args.gray16:
        with tempfile.TemporaryDirectory(prefix="bench-png16-") as tmp:
            rng = np.random.default_rng(0)
            for i in range(40):
                noise = rng.integers(0, 256, (512, 512), dtype=np.uint8)
                img = cv2.GaussianBlur(noise, (5, 5), 1.5).astype(np.uint16) * 257
                if args.gray16 == "noisy":
                    img += rng.integers(0, 64, (512, 512), dtype=np.uint16)
                cv2.imwrite(os.path.join(tmp, f"{i:03d}.png"), img.astype(np.uint16))
            args.folder = tmp
            return bench(args)
    return bench(args)


def bench(args) -> int:
    paths = sorted(glob.glob(os.path.join(args.folder, "*.png")))
    if not paths:
        print(f"no PNG in {args.folder}: run `python bench/bench_pipeline.py --reobserve` first (it renders the default)")
        return 1
    ref = [cv2.imread(p, cv2.IMREAD_UNCHANGED) for p in paths]
    todo = readers()
    if args.gray16:
        del todo["cv2.imread grayscale"]  # converts 16-bit samples to 8-bit
    for name, read in todo.items():
        if name == "read alone":
            continue
        same = all(a.dtype == r.dtype and a.shape == r.shape and np.array_equal(a, r)
                   for a, r in ((read(p), r) for p, r in zip(paths, ref)))
        if not same:
            raise SystemExit(f"{name}: pixels differ from cv2.imread's on {args.folder}")
    cpu: dict[str, list[float]] = {name: [] for name in todo}
    for _ in range(args.rounds):
        for name, read in todo.items():
            c0 = time.process_time()
            for p in paths:
                read(p)
            cpu[name].append((time.process_time() - c0) / len(paths) * 1e3)
    print(f"{len(paths)} PNGs of {args.folder}: {storage(paths[0])}")
    print(f"load (1 min) {os.getloadavg()[0]:.1f}; every reader's pixels bitwise equal to cv2.imread's")
    base = min(cpu["cv2.imread unchanged"])
    print(f"{'reader':>27} | {'CPU ms / image':>14} | {'/ imread':>8}")
    for name, v in cpu.items():
        print(f"{name:>27} | {min(v):14.3f} | {min(v) / base:8.2f}")
    print(f"(least of {args.rounds} rounds, readers alternated within each; process CPU)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""A tiny numpy raster kit: an RGB canvas, lines, rectangles, a 3×5 pixel font and a PNG writer
(zlib + struct), so that the benchmark draws its pictures without matplotlib."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path
from typing import Sequence, Tuple, Union

import numpy as np

Colour = Tuple[int, int, int]

#: Distinct colours for policies, in order.
PALETTE: Tuple[Colour, ...] = ((200, 30, 30), (30, 90, 220), (20, 150, 60), (230, 140, 0), (140, 50, 170), (0, 160, 170), (120, 120, 120))

# 3×5 glyphs, rows top to bottom, '#' = ink.
_GLYPHS = {
    "0": "###,#.#,#.#,#.#,###", "1": ".#.,##.,.#.,.#.,###", "2": "##.,..#,.#.,#..,###", "3": "##.,..#,.#.,..#,##.",
    "4": "#.#,#.#,###,..#,..#", "5": "###,#..,##.,..#,##.", "6": ".##,#..,###,#.#,###", "7": "###,..#,.#.,.#.,.#.",
    "8": "###,#.#,###,#.#,###", "9": "###,#.#,###,..#,##.", "a": ".#.,#.#,###,#.#,#.#", "b": "##.,#.#,##.,#.#,##.",
    "c": ".##,#..,#..,#..,.##", "d": "##.,#.#,#.#,#.#,##.", "e": "###,#..,##.,#..,###", "f": "###,#..,##.,#..,#..",
    "g": ".##,#..,#.#,#.#,.##", "h": "#.#,#.#,###,#.#,#.#", "i": "###,.#.,.#.,.#.,###", "j": "..#,..#,..#,#.#,.#.",
    "k": "#.#,#.#,##.,#.#,#.#", "l": "#..,#..,#..,#..,###", "m": "#.#,###,###,#.#,#.#", "n": "##.,#.#,#.#,#.#,#.#",
    "o": ".#.,#.#,#.#,#.#,.#.", "p": "##.,#.#,##.,#..,#..", "q": ".#.,#.#,#.#,##.,.##", "r": "##.,#.#,##.,#.#,#.#",
    "s": ".##,#..,.#.,..#,##.", "t": "###,.#.,.#.,.#.,.#.", "u": "#.#,#.#,#.#,#.#,###", "v": "#.#,#.#,#.#,#.#,.#.",
    "w": "#.#,#.#,###,###,#.#", "x": "#.#,#.#,.#.,#.#,#.#", "y": "#.#,#.#,.#.,.#.,.#.", "z": "###,..#,.#.,#..,###",
    ".": "...,...,...,...,.#.", "-": "...,...,###,...,...", ":": "...,.#.,...,.#.,...", "=": "...,###,...,###,...",
    "(": ".#.,#..,#..,#..,.#.", ")": ".#.,..#,..#,..#,.#.", "/": "..#,..#,.#.,#..,#..", "_": "...,...,...,...,###",
    "|": ".#.,.#.,.#.,.#.,.#.", "%": "#.#,..#,.#.,#..,#.#", " ": "...,...,...,...,...", "+": "...,.#.,###,.#.,...",
    ",": "...,...,...,.#.,#..", "*": "...,#.#,.#.,#.#,...",
}


class Canvas:
    """An RGB image (white background) with drawing helpers; coordinates are (column, row) pixels."""

    def __init__(self, width: int, height: int, background: Colour = (255, 255, 255)) -> None:
        self.img = np.empty((height, width, 3), np.uint8)
        self.img[:] = background

    @property
    def width(self) -> int:
        return self.img.shape[1]

    @property
    def height(self) -> int:
        return self.img.shape[0]

    def points(self, cols: np.ndarray, rows: np.ndarray, colour: Colour, thickness: int = 1) -> None:
        c = np.round(np.asarray(cols, dtype=np.float64)).astype(np.int64)
        r = np.round(np.asarray(rows, dtype=np.float64)).astype(np.int64)
        for dc in range(-(thickness // 2), thickness - thickness // 2):
            for dr in range(-(thickness // 2), thickness - thickness // 2):
                cc, rr = c + dc, r + dr
                ok = (cc >= 0) & (cc < self.width) & (rr >= 0) & (rr < self.height)
                self.img[rr[ok], cc[ok]] = colour

    def polyline(self, cols: Sequence[float], rows: Sequence[float], colour: Colour, thickness: int = 1) -> None:
        """Straight segments between consecutive points, drawn densely enough to be continuous."""
        c = np.asarray(cols, dtype=np.float64)
        r = np.asarray(rows, dtype=np.float64)
        if len(c) < 2:
            self.points(c, r, colour, thickness)
            return
        seg = np.maximum(np.ceil(np.hypot(np.diff(c), np.diff(r))), 1).astype(int)
        t = np.concatenate([np.linspace(0, 1, k, endpoint=False) for k in seg] + [np.array([1.0])])
        idx = np.concatenate([np.full(k, i) for i, k in enumerate(seg)] + [np.array([len(seg) - 1])])
        self.points(c[idx] + (c[idx + 1] - c[idx]) * t, r[idx] + (r[idx + 1] - r[idx]) * t, colour, thickness)

    def rect(self, c0: float, r0: float, c1: float, r1: float, colour: Colour, fill: bool = False) -> None:
        a, b = sorted((int(round(c0)), int(round(c1))))
        d, e = sorted((int(round(r0)), int(round(r1))))
        a, b, d, e = max(a, 0), min(b, self.width - 1), max(d, 0), min(e, self.height - 1)
        if a > b or d > e:
            return
        if fill:
            self.img[d : e + 1, a : b + 1] = colour
        else:
            self.img[d : e + 1, [a, b]] = colour
            self.img[[d, e], a : b + 1] = colour

    def text(self, col: int, row: int, s: str, colour: Colour = (0, 0, 0), scale: int = 2) -> int:
        """Writes ``s`` (lower-cased; unknown characters as blanks) with its top-left at (col, row);
        returns the column after the text."""
        x = col
        for ch in s.lower():
            glyph = _GLYPHS.get(ch, _GLYPHS[" "])
            for gr, line in enumerate(glyph.split(",")):
                for gc, px in enumerate(line):
                    if px == "#":
                        self.rect(x + gc * scale, row + gr * scale, x + gc * scale + scale - 1, row + gr * scale + scale - 1, colour, fill=True)
            x += 4 * scale
        return x

    @staticmethod
    def text_width(s: str, scale: int = 2) -> int:
        return len(s) * 4 * scale


def write_png(path: Union[str, Path], rgb: np.ndarray) -> Path:
    """Writes an (H, W, 3) uint8 array as an 8-bit RGB PNG."""
    a = np.ascontiguousarray(rgb, dtype=np.uint8)
    h, w, _ = a.shape
    raw = b"".join(b"\x00" + a[i].tobytes() for i in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    path = Path(path)
    path.write_bytes(png)
    return path


def read_png_size(path: Union[str, Path]) -> Tuple[int, int]:
    """(width, height) from a PNG header (used by the tests)."""
    data = Path(path).read_bytes()[:24]
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path} is not a PNG")
    return struct.unpack(">II", data[16:24])

"""Classic Houdini BGEO (``BgeoV``, version 5) point files, as partio and splashsurf read them.

Layout (big-endian): magic ``Bgeo``, char ``V``, int32 version 5; int32 counts nPoints, nPrims,
nPointGroups, nPrimGroups, nPointAttrib, nVertexAttrib, nPrimAttrib, nAttrib; the point attribute
table (int16 name length, name, int16 components, int32 type: 0 float, 1 int, 5 vector; defaults);
then per point x, y, z, w = 1 (float32) followed by its attribute values; trailer bytes 00 ff.
Houdini >= 12 reads this layout as ``.bhclassic`` (its ``.bgeo`` is a newer format).
"""
from __future__ import annotations

import struct

import numpy as np

TYPE_FLOAT, TYPE_INT, TYPE_VECTOR = 0, 1, 5


def write_bgeo(path, points: np.ndarray, attributes: dict[str, np.ndarray]) -> None:
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    n = len(pts)
    # (concatenate returns native byte order: convert to big-endian after it, then view as words)
    cols = [np.concatenate([pts, np.ones((n, 1), np.float32)], axis=1).astype(">f4").view(">u4")]
    table = b""
    for name, arr in attributes.items():
        a = np.asarray(arr)
        comps = 1 if a.ndim == 1 else a.shape[1]
        if np.issubdtype(a.dtype, np.integer):
            typ, data = TYPE_INT, a.astype(">i4").reshape(n, comps).view(">u4")
        else:
            typ = TYPE_VECTOR if comps == 3 else TYPE_FLOAT
            data = a.astype(">f4").reshape(n, comps).view(">u4")
        nb = name.encode()
        table += struct.pack(">h", len(nb)) + nb + struct.pack(">hi", comps, typ) + b"\0" * (4 * comps)
        cols.append(data)
    body = np.concatenate(cols, axis=1).astype(">u4").tobytes()
    head = b"Bgeo" + b"V" + struct.pack(">i", 5) + struct.pack(">8i", n, 0, 0, 0, len(attributes), 0, 0, 0)
    with open(path, "wb") as f:
        f.write(head + table + body + b"\x00\xff")


def read_bgeo(path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The points and point attributes of a classic BGEO v5 file, plain or gzip-compressed (the form
    SPlisHSPlasH ships and partio writes, which holds one particle primitive after the points: it is
    skipped)."""
    buf = open(path, "rb").read()
    if buf[:2] == b"\x1f\x8b":
        import gzip
        buf = gzip.decompress(buf)
    if buf[:5] != b"BgeoV" or struct.unpack(">i", buf[5:9])[0] != 5:
        raise ValueError(f"{path}: not a classic BGEO v5 file")
    n, nprim, _, _, nattr, _, _, _ = struct.unpack(">8i", buf[9:41])
    off = 41
    specs = []
    for _ in range(nattr):
        (ln,) = struct.unpack(">h", buf[off:off + 2]); off += 2
        name = buf[off:off + ln].decode(); off += ln
        comps, typ = struct.unpack(">hi", buf[off:off + 6]); off += 6 + 4 * comps
        specs.append((name, comps, typ))
    width = 4 + sum(c for _, c, _ in specs)
    if len(buf) < off + 4 * n * width:
        raise ValueError(f"{path}: truncated BGEO file ({n} points announced)")
    rec = np.frombuffer(buf, dtype=">u4", count=n * width, offset=off).reshape(n, width)
    if nprim == 0 and buf[off + 4 * n * width:] != b"\x00\xff":
        raise ValueError(f"{path}: bad BGEO trailer")
    pts = rec[:, :3].view(">f4").astype(np.float32)
    out, col = {}, 4
    for name, comps, typ in specs:
        part = rec[:, col:col + comps]
        part = part.view(">i4").astype(np.int32) if typ == TYPE_INT else part.view(">f4").astype(np.float32)
        out[name] = part[:, 0] if comps == 1 else part
        col += comps
    return pts, out

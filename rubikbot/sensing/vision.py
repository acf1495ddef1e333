"""Reading a cube's stickers from face images: lighting-normalised colour classification.

Each face image shows one face, upright in the facelet format's reading orientation (U seen from above
with B at the top, D from below with F at the top, the side faces with U at the top). The reader

1. finds the face in the image (the bounding box of the pixels that differ from the image border),
2. samples the middle of each of the 3×3 cells (a trimmed mean, so sticker edges and specks do not
   matter),
3. maps every sample into a lighting-normalised colour space: chromaticity (r, g, b)/(r+g+b), which
   removes the shading that differs from face to face, plus a small weight on saturation so that white
   is kept apart from pale colours,
4. clusters the 54 samples into six classes seeded by the six centre stickers (the centre of a face names
   its colour, so the references come from the scene's own lighting), re-estimating the class means,
5. refuses to guess: a sample that is too dark (shadowed or hidden), too far from every class, or nearly
   as close to a second class as to its own is an `UnreadableFaceletError` naming the facelet(s); a
   class that does not come out with nine members names its least certain stickers,
6. validates the result with `Cube.from_facelets` (impossible cubes are an `InvalidCubeError`).

Images are numpy arrays H×W×3 (or ×4) of uint8. `load_image`/`save_png` read and write PNG (8-bit,
non-interlaced; no imaging library needed), binary PPM (P6) and `.npy` arrays.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rubikbot.cube import FACES, Cube, InvalidCubeError


class UnreadableFaceletError(InvalidCubeError):
    """One or more stickers could not be classified; `facelets` names them (e.g. ["F7"])."""

    code = "unreadable"

    def __init__(self, message: str, facelets: list[str]) -> None:
        super().__init__(message)
        self.facelets = facelets


class ImageError(ValueError):
    """An image file that cannot be read (format, size). `face` names the face whose image it is,
    when known (set by `read_faces`)."""

    face: str | None = None


@dataclass(frozen=True)
class VisionSettings:
    """Thresholds of the reader (fractions are of the brightest sticker of the image set)."""

    cell_margin: float = 0.28        # part of each cell's width skipped at its borders when sampling
    min_brightness: float = 0.18     # a sample darker than this (relative) is unreadable
    max_distance: float = 0.16       # chromaticity distance beyond which a sample matches no class
    min_margin: float = 1.35         # second-nearest / nearest distance ratio below which it is ambiguous
    saturation_weight: float = 0.35  # weight of saturation next to chromaticity
    face_threshold: float = 40.0     # colour distance (0..441) from the border colour that is "face"


DEFAULT = VisionSettings()


@dataclass(frozen=True)
class Reading:
    """The result of reading six faces."""

    facelets: str                    # in face letters URFDLB, validated
    samples: np.ndarray              # 54×3 mean RGB of each sticker (0..255)
    distances: np.ndarray            # 54: distance of each sample to its class mean
    margins: np.ndarray              # 54: second-nearest / nearest distance


def facelet_name(k: int) -> str:
    return f"{FACES[k // 9]}{k % 9 + 1}"


# ------------------------------------------------------------------------------------------------
# Sampling


def _rgb(image) -> np.ndarray:
    a = np.asarray(image)
    if a.ndim != 3 or a.shape[2] not in (3, 4):
        raise ImageError(f"expected an H×W×3 colour image, got shape {a.shape}")
    return a[:, :, :3].astype(float)


def face_box(image, settings: VisionSettings = DEFAULT) -> tuple[int, int, int, int]:
    """(top, bottom, left, right) of the face: pixels that differ from the border colour."""
    a = _rgb(image)
    h, w, _ = a.shape
    if h < 9 or w < 9:
        raise ImageError(f"image of {w}×{h} pixels is too small to show 3×3 stickers")
    border = np.concatenate([a[0], a[-1], a[:, 0], a[:, -1]])
    bg = np.median(border, axis=0)
    diff = np.linalg.norm(a - bg, axis=2) > settings.face_threshold
    rows = np.where(diff.mean(axis=1) > 0.15)[0]
    cols = np.where(diff.mean(axis=0) > 0.15)[0]
    if len(rows) < 3 or len(cols) < 3:
        return 0, h, 0, w  # the face fills the image (or nothing stands out): use it all
    top, bottom, left, right = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    # The detected box must be roughly square (a face seen head on); otherwise use the whole image.
    bh, bw = bottom - top, right - left
    if min(bh, bw) < 0.5 * max(bh, bw):
        return 0, h, 0, w
    return int(top), int(bottom), int(left), int(right)


def sample_face(image, settings: VisionSettings = DEFAULT, box=None) -> np.ndarray:
    """9×3 mean RGB of the middle of each cell, in reading order."""
    a = _rgb(image)
    top, bottom, left, right = box if box is not None else face_box(image, settings)
    out = np.zeros((9, 3))
    ch, cw = (bottom - top) / 3.0, (right - left) / 3.0
    m = settings.cell_margin
    for i in range(9):
        r, c = divmod(i, 3)
        y0, y1 = int(round(top + (r + m) * ch)), int(round(top + (r + 1 - m) * ch))
        x0, x1 = int(round(left + (c + m) * cw)), int(round(left + (c + 1 - m) * cw))
        y1, x1 = max(y1, y0 + 1), max(x1, x0 + 1)
        patch = a[y0:y1, x0:x1].reshape(-1, 3)
        # Trimmed mean: drop the darkest and brightest fifth (edges, highlights).
        lum = patch.sum(axis=1)
        lo, hi = np.percentile(lum, [20, 80])
        keep = patch[(lum >= lo) & (lum <= hi)]
        out[i] = (keep if len(keep) else patch).mean(axis=0)
    return out


def features(samples: np.ndarray, settings: VisionSettings = DEFAULT) -> np.ndarray:
    """Lighting-normalised features: chromaticity (3) and weighted saturation (1)."""
    s = np.asarray(samples, dtype=float)
    total = s.sum(axis=1, keepdims=True)
    chroma = s / np.maximum(total, 1e-9)
    mx, mn = s.max(axis=1), s.min(axis=1)
    sat = (mx - mn) / np.maximum(mx, 1e-9)
    return np.hstack([chroma, settings.saturation_weight * sat[:, None]])


# ------------------------------------------------------------------------------------------------
# Classification


def classify(samples: np.ndarray, settings: VisionSettings = DEFAULT) -> Reading:
    """Classify 54 sticker samples (Kociemba order) into faces; raise rather than guess."""
    samples = np.asarray(samples, dtype=float)
    if samples.shape != (54, 3):
        raise ValueError(f"expected 54×3 samples, got {samples.shape}")
    bright = samples.max(axis=1)
    ref = float(np.percentile(bright, 90))
    dark = [k for k in range(54) if bright[k] < settings.min_brightness * ref]
    if dark:
        names = [facelet_name(k) for k in dark]
        raise UnreadableFaceletError(f"cannot read facelet{'s' if len(names) > 1 else ''} "
                                     f"{', '.join(names)}: too dark (hidden or shadowed)", names)
    feats = features(samples, settings)
    centres = [4 + 9 * f for f in range(6)]
    means = feats[centres].copy()
    cd = np.linalg.norm(means[:, None] - means[None], axis=2) + np.eye(6) * 9
    if cd.min() < settings.max_distance * 0.5:
        i, j = np.unravel_index(np.argmin(cd), cd.shape)
        names = [facelet_name(centres[i]), facelet_name(centres[j])]
        raise UnreadableFaceletError(f"centre stickers {names[0]} and {names[1]} look the same colour", names)
    labels = np.zeros(54, dtype=int)
    for _ in range(10):
        d = np.linalg.norm(feats[:, None] - means[None], axis=2)
        new = d.argmin(axis=1)
        new[centres] = np.arange(6)
        if np.array_equal(new, labels) and _ > 0:
            break
        labels = new
        for f in range(6):
            means[f] = feats[labels == f].mean(axis=0)
    d = np.linalg.norm(feats[:, None] - means[None], axis=2)
    own = d[np.arange(54), labels]
    other = np.where(np.eye(6, dtype=bool)[labels], np.inf, d).min(axis=1)
    margin = other / np.maximum(own, 1e-9)
    bad = [k for k in range(54) if k not in centres
           and (own[k] > settings.max_distance or margin[k] < settings.min_margin)]
    if bad:
        names = [facelet_name(k) for k in bad]
        detail = ", ".join(f"{facelet_name(k)} (between {FACES[labels[k]]} and "
                           f"{FACES[int(np.argsort(d[k])[1])]})" for k in bad)
        raise UnreadableFaceletError(f"cannot read facelet{'s' if len(names) > 1 else ''} {detail}", names)
    counts = np.bincount(labels, minlength=6)
    if (counts != 9).any():
        over = [f for f in range(6) if counts[f] > 9]
        suspects = []
        for f in over:
            members = [k for k in range(54) if labels[k] == f and k not in centres]
            members.sort(key=lambda k: -own[k] / margin[k])
            suspects += members[: counts[f] - 9]
        names = [facelet_name(k) for k in sorted(suspects)]
        summary = ", ".join(f"{FACES[f]} x{counts[f]}" for f in range(6) if counts[f] != 9)
        raise UnreadableFaceletError(f"colour counts are not nine each ({summary}); least certain: "
                                     f"{', '.join(names)}", names)
    facelets = "".join(FACES[f] for f in labels)
    Cube.from_facelets(facelets)  # raises InvalidCubeError for an impossible cube
    return Reading(facelets, samples, own, margin)


def read_faces(images: dict[str, np.ndarray], settings: VisionSettings = DEFAULT) -> Reading:
    """Read six face images (keys U R F D L B) into a validated facelet string."""
    missing = [f for f in FACES if f not in images]
    if missing:
        raise ValueError(f"missing face image{'s' if len(missing) > 1 else ''} {', '.join(missing)}")
    rows = []
    for f in FACES:
        try:
            rows.append(sample_face(images[f], settings))
        except ImageError as exc:
            err = ImageError(f"face {f}: {exc}")
            err.face = f
            raise err from None
    return classify(np.vstack(rows), settings)


# ------------------------------------------------------------------------------------------------
# Image files


def save_png(path, image) -> None:
    """Write an H×W×3 (or ×4) uint8 array as a PNG file."""
    a = np.ascontiguousarray(np.asarray(image, dtype=np.uint8))
    if a.ndim == 2:
        a = np.repeat(a[:, :, None], 3, axis=2)
    h, w, c = a.shape
    colour_type = {3: 2, 4: 6}[c]
    raw = b"".join(b"\x00" + a[y].tobytes() for y in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, colour_type, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b"")
    from rubikbot.files import write_atomic

    write_atomic(path, png)  # never through a FIFO, a device or a link; never half-written


MAX_IMAGE_BYTES = 256 * 1024 * 1024
"""Largest image file read (a 40-megapixel PNG is well under this; /dev/zero is refused at once)."""

MAX_PIXELS = 40_000_000
"""Largest image read (a face photo needs far fewer; a bigger header is damage, not a picture)."""


def _read_png(data: bytes, name: str) -> np.ndarray:
    pos = 8
    header = None
    idat = []
    palette = None
    while pos + 8 <= len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        tag = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if tag == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif tag == b"PLTE":
            palette = np.frombuffer(body, dtype=np.uint8).reshape(-1, 3)
        elif tag == b"IDAT":
            idat.append(body)
        elif tag == b"IEND":
            break
    if header is None:
        raise ImageError(f"{name}: not a PNG file (no IHDR)")
    w, h, depth, colour_type, _c, _f, interlace = header
    channels = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}.get(colour_type)
    if depth != 8 or interlace != 0 or channels is None:
        raise ImageError(f"{name}: only 8-bit non-interlaced PNG is supported "
                         f"(bit depth {depth}, colour type {colour_type}, interlace {interlace})")
    if w * h > MAX_PIXELS:
        raise ImageError(f"{name}: {w}×{h} pixels is too large for a face image "
                         f"(at most {MAX_PIXELS // 1_000_000} megapixels)")
    stride = w * channels
    raw = zlib.decompressobj().decompress(b"".join(idat), h * (stride + 1))  # no more than the pixels
    if len(raw) < h * (stride + 1):
        raise ImageError(f"{name}: truncated PNG ({len(raw)} bytes of pixel data for {w}×{h} pixels)")
    out = np.zeros((h, stride), dtype=np.uint8)
    prev = np.zeros(stride, dtype=np.int32)
    bpp = channels
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = np.frombuffer(raw, dtype=np.uint8, count=stride, offset=y * (stride + 1) + 1).astype(np.int32)
        if f == 0:
            cur = line
        elif f == 1:  # Sub: a running sum along each channel
            cur = np.cumsum(line.reshape(w, bpp), axis=0).reshape(-1) & 0xFF
        elif f == 2:
            cur = (line + prev) & 0xFF
        elif f in (3, 4):
            cur = np.zeros(stride, dtype=np.int32)
            zero = np.zeros(bpp, dtype=np.int32)
            for x in range(0, stride, bpp):
                a = cur[x - bpp:x] if x else zero
                b = prev[x:x + bpp]
                if f == 3:
                    pred = (a + b) // 2
                else:
                    c = prev[x - bpp:x] if x else zero
                    pa, pb, pc = np.abs(b - c), np.abs(a - c), np.abs(a + b - 2 * c)
                    pred = np.where((pa <= pb) & (pa <= pc), a, np.where(pb <= pc, b, c))
                cur[x:x + bpp] = (line[x:x + bpp] + pred) & 0xFF
        else:
            raise ImageError(f"{name}: bad PNG filter type {f} on row {y}")
        out[y] = cur
        prev = cur
    img = out.reshape(h, w, channels)
    if colour_type == 3:
        if palette is None:
            raise ImageError(f"{name}: palette PNG without a palette")
        return palette[img[:, :, 0]]
    if channels in (1, 2):
        return np.repeat(img[:, :, :1], 3, axis=2)
    return img[:, :, :3]


def _read_ppm(data: bytes, name: str) -> np.ndarray:
    tokens = []
    pos = 0
    while len(tokens) < 4:
        while pos < len(data) and data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            while pos < len(data) and data[pos:pos + 1] != b"\n":
                pos += 1
            continue
        start = pos
        while pos < len(data) and not data[pos:pos + 1].isspace():
            pos += 1
        tokens.append(data[start:pos])
    if tokens[0] != b"P6" or int(tokens[3]) != 255:
        raise ImageError(f"{name}: only binary 8-bit PPM (P6) is supported")
    w, h = int(tokens[1]), int(tokens[2])
    pixels = np.frombuffer(data, dtype=np.uint8, count=w * h * 3, offset=pos + 1)
    return pixels.reshape(h, w, 3)


def load_image(path) -> np.ndarray:
    """An H×W×3 uint8 array from a PNG, binary PPM or .npy file."""
    from rubikbot.files import UnreadableFile, read_bytes

    path = Path(path)
    try:
        data = read_bytes(path, MAX_IMAGE_BYTES)
    except UnreadableFile as exc:
        raise ImageError(f"{path}: cannot read ({exc})") from None
    try:
        if data.startswith(b"\x89PNG\r\n\x1a\n"):
            return _read_png(data, str(path))
        if data.startswith(b"P6"):
            return _read_ppm(data, str(path))
        if data.startswith(b"\x93NUMPY"):
            arr = np.load(path, mmap_mode="r")  # a header that claims more than the file holds fails here
            if arr.ndim != 3 or arr.shape[2] not in (3, 4):
                raise ImageError(f"{path}: expected an H×W×3 colour image, got shape {arr.shape}")
            if arr.shape[0] * arr.shape[1] > MAX_PIXELS:
                raise ImageError(f"{path}: {arr.shape[1]}×{arr.shape[0]} pixels is too large for a face "
                                 f"image (at most {MAX_PIXELS // 1_000_000} megapixels)")
            return np.asarray(arr)[:, :, :3].astype(np.uint8)
    except (zlib.error, struct.error, ValueError, IndexError) as exc:
        if isinstance(exc, ImageError):
            raise
        raise ImageError(f"{path}: corrupt image ({exc})") from exc
    raise ImageError(f"{path}: not a PNG, PPM (P6) or .npy image")

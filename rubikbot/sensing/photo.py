"""Finding a cube face in a photo: the 3×3 sticker lattice, its homography and the nine samples.

The reader (docs/inspect.md) works on a copy of the photo scaled so that its shorter side is
`WORK_SIDE` pixels:

1. **Sticker candidates.** Stickers are bright next to the dark plastic around them, whatever the
   light: a pixel belongs to a candidate when its brightness (largest channel) is at least
   `gap_ratio` of the brightest pixel within a window around it. Connected regions of such pixels
   are kept when their size and shape are those of a square seen in perspective: the ratio of area
   to the second moments is that of a parallelogram, and the moments' aspect is moderate.
2. **Lattice.** Each candidate's second moments give the affine map that makes it a unit square; in
   that frame its neighbours sit on a square lattice at one pitch. The lattice angle and pitch are
   estimated from the nearest neighbours that agree on it (a face beside a chequered cloth has
   neighbours on both lattices), every candidate nearby is given integer lattice
   coordinates, and the 3×3 window with the most stickers is kept. A homography from lattice to image
   is fitted to the stickers found (at least `min_stickers`) and refined twice.
3. **Choice.** Of all lattices found, the one with the most stickers wins, then the largest (a face
   seen head on is larger than the cube's other faces in the same photo).
4. **Samples.** The homography maps a grid of points within each cell's middle to the full-size
   photo; the sample is the per-channel median of those points after dropping highlights (glare),
   and the spread of the points is kept as a measure of how uniform the sticker is, with the colours
   of the two groups its points fall into (a finger over part of a sticker) and the neighbouring
   faces' stickers seen just beyond the rim.

Only numpy and Pillow (for resizing) are used; docs/inspect.md gives the measurement behind that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

WORK_SIDE = 600
"""Shorter side of the working copy, pixels (small images are scaled up, large ones down)."""
WORK_MAX = 1000
"""Longest side of the working copy, pixels."""


class NoFaceFoundError(ValueError):
    """No 3×3 sticker lattice was found in the image."""


@dataclass(frozen=True)
class FinderSettings:
    gap_ratio: float = 0.5        # a sticker pixel is at least this bright relative to its window's brightest
    window: float = 0.06          # that window's side, as a fraction of the working copy's shorter side
    min_sticker: float = 0.018    # smallest sticker side, fraction of the shorter side
    max_sticker: float = 0.45     # largest sticker side
    min_fill: float = 0.80        # area / (12·sqrt(det of second moments)): 1 for a parallelogram
    max_fill: float = 1.12
    max_aspect: float = 1.8       # ratio of the second moments' principal axes
    edge: float = 28.0            # colour gradient (sRGB units per pixel) that separates regions
    min_saturation: float = 0.3   # (max − min) / max of a coloured sticker's pixels, for the glare segmentation
    tolerance: float = 0.3        # distance from a lattice point, in pitches, that counts as on it
    min_stickers: int = 4         # stickers a lattice needs
    min_gaps: float = 0.6         # fraction of the gaps and rim stretches around the cells that must be dark
    sample_half: float = 0.27     # half-side of each cell's sampled middle, in pitches


DEFAULT_FINDER = FinderSettings()


@dataclass(frozen=True)
class Grid:
    """A face found in an image: the homography from lattice to image coordinates.

    Lattice coordinates (a, b) put the nine sticker centres at a, b ∈ {−1, 0, 1}, a to the right and
    b downwards as the face is read when `quarter_turns` is 0; the face's outline is a, b = ±1.5.
    Image coordinates are (column, row) of the full-size image.
    """

    homography: np.ndarray          # 3×3, lattice (a, b, 1) → image (x, y, w)
    found: tuple[tuple[int, int], ...]  # lattice cells (a, b) where a sticker candidate was detected

    def to_image(self, points) -> np.ndarray:
        p = np.atleast_2d(np.asarray(points, float))
        with np.errstate(all="ignore"):  # a degenerate fit maps points far away: not a warning
            q = np.hstack([p, np.ones((len(p), 1))]) @ self.homography.T
            w = q[:, 2:3]
            w = np.where(np.abs(w) < 1e-12, 1e-12, w)
            out = q[:, :2] / w
        if np.isfinite(out).all():
            return out
        return np.nan_to_num(out, nan=1e9, posinf=1e9, neginf=-1e9)

    def cell_centres(self) -> np.ndarray:
        """9×2 image points of the cells in reading order (row by row, as the lattice lies)."""
        return self.to_image([(a, b) for b in (-1, 0, 1) for a in (-1, 0, 1)])

    def outline(self) -> np.ndarray:
        return self.to_image([(-1.5, -1.5), (1.5, -1.5), (1.5, 1.5), (-1.5, 1.5)])

    def up_angle(self) -> float:
        """Angle in degrees from the image's up direction to the lattice's up (−b), clockwise."""
        c, t = self.to_image([(0, 0), (0, -1)])
        d = t - c
        return math.degrees(math.atan2(d[0], -d[1]))

    def size(self) -> float:
        """Square root of the outline's area in pixels."""
        o = self.outline()
        x, y = o[:, 0], o[:, 1]
        return math.sqrt(abs(0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))))


@dataclass(frozen=True)
class FaceSamples:
    """What was read from one face image, for each of the face's four possible orientations."""

    grid: Grid
    colours: np.ndarray            # 9×3 linear RGB (0..1) per cell in the grid's own reading order
    spread: np.ndarray             # 9: median absolute deviation of each cell's points (linear units)
    deviations: tuple[float, ...]  # 4: angle of the face's up from the image's up, per quarter turn
    parts: np.ndarray | None = None  # 9×2×3 linear RGB of the two groups of each cell's points (NaN: none)
    rim: np.ndarray | None = None    # 12×3 linear RGB of the stickers seen just beyond the rim (NaN: none)

    def oriented(self, quarter_turns: int) -> "FaceSamples":
        """The samples in reading order when the face's up is the grid's up turned clockwise
        `quarter_turns` times (0 = the grid as found)."""
        order = rotation_order(quarter_turns)
        return FaceSamples(self.grid, self.colours[order], self.spread[order], self.deviations,
                           None if self.parts is None else self.parts[order],
                           None if self.rim is None else np.roll(self.rim, -3 * quarter_turns, axis=0))


def rotation_order(quarter_turns: int) -> np.ndarray:
    """Indices such that cells[order] reads the face turned `quarter_turns` × 90° clockwise."""
    grid = np.arange(9).reshape(3, 3)
    return np.rot90(grid, quarter_turns % 4).reshape(-1)


# ------------------------------------------------------------------------------------------------
# Image operations (numpy)


def srgb_to_linear(values: np.ndarray) -> np.ndarray:
    """Linear RGB (0..1) of sRGB values (0..255)."""
    s = np.asarray(values, float) / 255.0
    return np.where(s <= 0.04045, s / 12.92, ((s + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(linear: np.ndarray) -> np.ndarray:
    """sRGB values (0..255, float) of linear RGB, clipped to 0..1 first."""
    c = np.clip(linear, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055) * 255.0


def brightness(image: np.ndarray) -> np.ndarray:
    """The largest of the three channels of each pixel (float32)."""
    return np.maximum(np.maximum(image[:, :, 0], image[:, :, 1]), image[:, :, 2]).astype(np.float32)


def max_filter(image: np.ndarray, size: int) -> np.ndarray:
    """About the largest value in a size×size window around each pixel: the maxima of blocks of
    about size/6 pixels, a separable maximum over 7 blocks, repeated back to full size."""
    h, w = image.shape
    block = max(1, int(size) // 6)
    hb, wb = -(-h // block), -(-w // block)
    padded = np.pad(image, ((0, hb * block - h), (0, wb * block - w)), mode="edge")
    coarse = padded[0::block, 0::block].copy()
    for i in range(block):
        for j in range(block):
            np.maximum(coarse, padded[i::block, j::block], out=coarse)
    for axis in (0, 1):
        n = coarse.shape[axis]
        p = np.pad(coarse, [(3, 3) if a == axis else (0, 0) for a in range(2)], mode="edge")
        acc = np.take(p, range(0, n), axis=axis)
        for k in range(1, 7):
            acc = np.maximum(acc, np.take(p, range(k, k + n), axis=axis))
        coarse = acc
    return np.repeat(np.repeat(coarse, block, axis=0), block, axis=1)[:h, :w]


def colour_gradient(image: np.ndarray) -> np.ndarray:
    """Per pixel, the largest over channels of |∂x| + |∂y| of a 3×3 box-smoothed copy (central
    differences, sRGB units per pixel)."""
    from PIL import Image, ImageFilter

    box = np.asarray(Image.fromarray(image).filter(ImageFilter.BoxBlur(1))).astype(np.int16)
    q = np.pad(box, ((1, 1), (1, 1), (0, 0)), mode="edge")
    g = np.abs(q[1:-1, 2:] - q[1:-1, :-2]) + np.abs(q[2:, 1:-1] - q[:-2, 1:-1])
    return np.maximum(np.maximum(g[:, :, 0], g[:, :, 1]), g[:, :, 2]) / 2.0


@dataclass(frozen=True)
class Runs:
    """The 4-connected regions of a mask as runs of set pixels along rows."""

    row: np.ndarray      # row of each run
    start: np.ndarray    # first column
    stop: np.ndarray     # one past the last column
    label: np.ndarray    # region of each run, 0..count−1
    count: int


def region_runs(mask: np.ndarray) -> Runs:
    """Cut the mask into runs along each row, join each run to the runs of the row above that overlap
    it, and reduce the graph of runs to its components by rounds of taking the smallest label along
    each edge followed by pointer jumping."""
    h, w = mask.shape
    stride = w + 1
    padded = np.zeros((h, stride), dtype=np.int8)
    padded[:, :w] = mask
    step = np.diff(np.concatenate([[0], padded.ravel()]))
    starts = np.nonzero(step == 1)[0]          # flat index (row·(w+1) + col) where a run starts
    ends = np.nonzero(step == -1)[0]           # one past its end
    n = len(starts)
    rows = starts // stride
    if n == 0:
        empty = np.zeros(0, dtype=np.int64)
        return Runs(empty, empty, empty, empty, 0)
    # Runs of the row above overlapping run j: start < end_j − stride and end > start_j − stride.
    lo = np.searchsorted(ends, starts - stride, side="right")
    hi = np.searchsorted(starts, ends - stride, side="left")
    lo = np.maximum(lo, np.searchsorted(rows, rows - 1, side="left"))
    hi = np.minimum(hi, np.searchsorted(rows, rows, side="left"))
    counts = np.maximum(hi - lo, 0)
    a = np.repeat(np.arange(n), counts)
    b = np.repeat(lo, counts) + (np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts))
    label = np.arange(n)
    while True:
        before = label.copy()
        m = np.minimum(label[a], label[b])
        np.minimum.at(label, a, m)
        np.minimum.at(label, b, m)
        for _ in range(4):
            label = label[label]
        if np.array_equal(label, before):
            break
    roots, run_label = np.unique(label, return_inverse=True)
    return Runs(rows, starts - rows * stride, ends - rows * stride, run_label, len(roots))


def label_regions(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """4-connected regions of a boolean mask: (labels with −1 for background, count)."""
    runs = region_runs(mask)
    h, w = mask.shape
    out = np.full((h, w), -1, dtype=np.int32)
    lengths = runs.stop - runs.start
    flat = runs.row * w + runs.start
    idx = np.repeat(flat, lengths) + (np.arange(lengths.sum()) - np.repeat(np.cumsum(lengths) - lengths, lengths))
    out.ravel()[idx] = np.repeat(runs.label.astype(np.int32), lengths)
    return out, runs.count


def fit_homography(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Least-squares homography mapping src (n×2) to dst (n×2), n ≥ 4, by normalised DLT."""
    def normaliser(p):
        m = p.mean(axis=0)
        s = math.sqrt(2) / max(np.sqrt(((p - m) ** 2).sum(axis=1)).mean(), 1e-9)
        return np.array([[s, 0, -s * m[0]], [0, s, -s * m[1]], [0, 0, 1]])

    ts, td = normaliser(src), normaliser(dst)
    s = np.hstack([src, np.ones((len(src), 1))]) @ ts.T
    d = np.hstack([dst, np.ones((len(dst), 1))]) @ td.T
    x, y, u, v = s[:, 0:1], s[:, 1:2], d[:, 0:1], d[:, 1:2]
    zero, one = np.zeros_like(x), np.ones_like(x)
    rows = np.vstack([np.hstack([-x, -y, -one, zero, zero, zero, u * x, u * y, u]),
                      np.hstack([zero, zero, zero, -x, -y, -one, v * x, v * y, v])])
    _, _, vt = np.linalg.svd(rows)
    h = vt[-1].reshape(3, 3)
    h = np.linalg.inv(td) @ h @ ts
    return h / (h[2, 2] if abs(h[2, 2]) > 1e-12 else 1e-12)


# ------------------------------------------------------------------------------------------------
# Finding the lattice


@dataclass(frozen=True)
class _Candidates:
    centres: np.ndarray   # n×2 (x, y) in working pixels
    areas: np.ndarray     # n
    shapes: np.ndarray    # n×2×2 whitening maps (image offset → unit-square frame)


def _candidates(work: np.ndarray, settings: FinderSettings) -> _Candidates:
    """Sticker candidates from a few segmentations (glare and shadows defeat different ones),
    with those found twice kept once."""
    value = brightness(work)
    local = max_filter(value, int(settings.window * min(work.shape[:2])))
    gradient = colour_gradient(work)
    short = min(work.shape[:2])
    found = [_regions((value >= ratio * local) & (value > 12) & (gradient < edge), settings, short)
             for ratio, edge in ((settings.gap_ratio, settings.edge), (settings.gap_ratio + 0.2, settings.edge),
                                 (settings.gap_ratio, settings.edge / 2))]
    # Glare adds white light to stickers and the plastic between them alike, so a bright patch
    # joins the stickers under it; their colour still tells them from the grey plastic.
    low = np.minimum(np.minimum(work[:, :, 0], work[:, :, 1]), work[:, :, 2]).astype(np.float32)
    saturated = (value - low) >= settings.min_saturation * np.maximum(value, 1.0)
    found.append(_regions(saturated & (value > 12) & (gradient < settings.edge), settings, short))
    centres = np.vstack([c.centres for c in found])
    areas = np.concatenate([c.areas for c in found])
    shapes = np.concatenate([c.shapes for c in found])
    keep: list[int] = []
    for k in range(len(areas)):
        if not keep or (np.linalg.norm(centres[keep] - centres[k], axis=1) > 0.25 * np.sqrt(areas[keep])).all():
            keep.append(k)
    return _Candidates(centres[keep].reshape(-1, 2), areas[keep], shapes[keep].reshape(-1, 2, 2))


def _regions(mask: np.ndarray, settings: FinderSettings, short: int) -> _Candidates:
    """The regions of a mask that have the size and shape of a sticker."""
    runs = region_runs(mask)
    count = runs.count
    # Moments of each region summed over its runs: a run covers columns start..stop−1 of one row.
    length = (runs.stop - runs.start).astype(float)
    first, last = runs.start.astype(float), (runs.stop - 1).astype(float)
    sum_x = length * (first + last) / 2
    sum_xx = (last * (last + 1) * (2 * last + 1) - (first - 1) * first * (2 * first - 1)) / 6
    y = runs.row.astype(float)
    ids = runs.label
    area = np.bincount(ids, length, count)
    sx, sy = np.bincount(ids, sum_x, count), np.bincount(ids, length * y, count)
    sxx, syy, sxy = (np.bincount(ids, sum_xx, count), np.bincount(ids, length * y * y, count),
                     np.bincount(ids, sum_x * y, count))
    lo, hi = (settings.min_sticker * short) ** 2, (settings.max_sticker * short) ** 2
    keep = (area >= lo) & (area <= hi)
    a = area[keep]
    mx, my = sx[keep] / a, sy[keep] / a
    cxx = sxx[keep] / a - mx * mx + 1 / 12
    cyy = syy[keep] / a - my * my + 1 / 12
    cxy = sxy[keep] / a - mx * my
    det = np.maximum(cxx * cyy - cxy * cxy, 1e-9)
    fill = a / (12 * np.sqrt(det))
    tr = cxx + cyy
    disc = np.sqrt(np.maximum(tr * tr / 4 - det, 0))
    aspect = np.sqrt((tr / 2 + disc) / np.maximum(tr / 2 - disc, 1e-9))
    good = (fill >= settings.min_fill) & (fill <= settings.max_fill) & (aspect <= settings.max_aspect)
    cov = np.stack([np.stack([cxx, cxy], -1), np.stack([cxy, cyy], -1)], -2)[good]
    # Whitening: W = (12·Σ)^(−1/2) maps the sticker to a unit square (up to a rotation).
    vals, vecs = np.linalg.eigh(12 * cov)
    white = vecs @ (np.eye(2)[None] / np.sqrt(vals)[:, :, None]) @ np.transpose(vecs, (0, 2, 1))
    return _Candidates(np.stack([mx[good], my[good]], axis=1), a[good], white)


def _lattice_windows(seed: int, cand: _Candidates, settings: FinderSettings):
    """The 3×3 windows of the lattice through candidate `seed` with (nearly) the most stickers:
    (candidate indices, their lattice cells with the window's middle at (0, 0))."""
    c0, wm = cand.centres[seed], cand.shapes[seed]
    side = math.sqrt(cand.areas[seed])
    near = np.nonzero((np.abs(cand.centres - c0).max(axis=1) < 4.0 * side)
                      & (cand.areas > 0.35 * cand.areas[seed]) & (cand.areas < 2.8 * cand.areas[seed]))[0]
    offsets = (cand.centres[near] - c0) @ wm.T
    dist = np.linalg.norm(offsets, axis=1)
    direct = (dist > 0.85) & (dist < 1.6)
    if not direct.any():
        return []
    turned = np.exp(4j * np.arctan2(offsets[direct, 1], offsets[direct, 0]))  # a square lattice's angle, ×4
    windows = []
    for agree in _angle_groups(turned):
        theta = np.angle(turned[agree].sum()) / 4
        rot = np.array([[math.cos(theta), math.sin(theta)], [-math.sin(theta), math.cos(theta)]])
        local = offsets @ rot.T
        pitch = float(np.median(np.abs(local[direct][agree]).max(axis=1)))
        g = local / pitch
        cells = np.round(g)
        on = (np.abs(g - cells).max(axis=1) < settings.tolerance) & (np.abs(cells).max(axis=1) <= 2)
        for oa in (-2, -1, 0):
            for ob in (-2, -1, 0):
                inside = on & (cells[:, 0] >= oa) & (cells[:, 0] <= oa + 2) & (cells[:, 1] >= ob) & (cells[:, 1] <= ob + 2)
                windows.append((int(inside.sum()), near[inside], cells[inside] - np.array([oa + 1, ob + 1])))
    most = max(w[0] for w in windows)
    # A covered sticker can make the wrong window look as good: every window nearly as full is tried.
    return [(members, lattice) for count, members, lattice in windows if count >= max(settings.min_stickers, most - 1)]


def _angle_groups(turned: np.ndarray, within: float = math.radians(10), groups: int = 2) -> list[np.ndarray]:
    """The neighbours that agree on the lattice's angle (within ±`within`), largest group first, at
    most `groups` groups of two or more (the whole set when none agrees): a face beside a chequered
    cloth or a tiled wall has neighbours of both lattices, whose mean angle is neither's.
    `turned` holds each neighbour's direction as exp(4i·angle), so the four sides of a square agree."""
    close = np.real(turned[:, None] * np.conj(turned[None, :])) > math.cos(4 * within)
    out: list[np.ndarray] = []
    taken = np.zeros(len(turned), bool)
    while len(out) < groups:
        support = (close & ~taken[None, :]).sum(axis=1)
        support[taken] = 0
        best = int(np.argmax(support))
        if support[best] < 2 and out:
            break
        agree = close[best] & ~taken
        if support[best] < 2:
            agree = np.ones(len(turned), bool)
        out.append(agree)
        taken |= agree
        if taken.all():
            break
    return out


_CELLS = np.array([(a, b) for b in (-1, 0, 1) for a in (-1, 0, 1)], float)
"""The nine cells' lattice coordinates in reading order."""


def _refine(members, lattice, cand: _Candidates, settings: FinderSettings):
    """Fit a homography to a window's stickers, re-match the candidates nearest each of the nine
    cells and refit, until the stickers matched stay the same (at most three rounds)."""
    lattice = np.asarray(lattice, float)
    for _round in range(3):
        if len(np.unique(lattice[:, 0])) < 2 or len(np.unique(lattice[:, 1])) < 2:
            return None  # all in one row or column: no homography
        hom = fit_homography(lattice, cand.centres[members])
        points = Grid(hom, ()).to_image(np.vstack([_CELLS, [(1, 0), (0, 1)]]))
        targets = points[:9]
        pitch = 0.5 * (np.linalg.norm(points[9] - points[4]) + np.linalg.norm(points[10] - points[4]))
        d = np.linalg.norm(cand.centres[None, :, :] - targets[:, None, :], axis=2)
        nearest = d.argmin(axis=1)
        ok = d[np.arange(9), nearest] < settings.tolerance * pitch
        new_members = nearest[ok]
        if len(new_members) < settings.min_stickers or len(np.unique(new_members)) < len(new_members):
            return None
        same = len(new_members) == len(members) and np.array_equal(new_members, members) \
            and np.array_equal(_CELLS[ok], lattice)
        members, lattice = new_members, _CELLS[ok]
        if same:
            return hom, tuple((int(a), int(b)) for a, b in lattice)
    if len(np.unique(lattice[:, 0])) < 2 or len(np.unique(lattice[:, 1])) < 2:
        return None
    return fit_homography(lattice, cand.centres[members]), tuple((int(a), int(b)) for a, b in lattice)


def working_copy(image: np.ndarray) -> tuple[np.ndarray, float]:
    """The image scaled for finding the lattice, and the scale (working pixels per image pixel)."""
    from PIL import Image

    h, w = image.shape[:2]
    scale = WORK_SIDE / min(h, w)
    scale = min(scale, WORK_MAX / max(h, w))
    size = (max(1, round(w * scale)), max(1, round(h * scale)))
    resample = Image.Resampling.BILINEAR if scale > 1 else Image.Resampling.BOX
    work = np.asarray(Image.fromarray(np.ascontiguousarray(image[:, :, :3])).resize(size, resample))
    return work, size[0] / w


def gap_darkness(value: np.ndarray, grid: Grid, settings_gap: float = 0.8) -> float:
    """Fraction of the 12 gaps between neighbouring cells and the 12 stretches of the face's rim
    that are darker than `settings_gap` of the (darker) cell beside them (a cube's stickers sit on
    dark plastic; thin gaps blur). Each is probed along a short segment across it; its darkest
    point counts."""
    across = np.linspace(-0.1, 0.1, 9)
    probes, beside = [], []   # 24 segments (9 points each) and the cells next to each (2 points)
    for b in (-1, 0, 1):
        for a in (-1.5, -0.5, 0.5, 1.5):
            inner = [a - 0.5, a + 0.5] if abs(a) < 1 else [a - 0.5 * np.sign(a)] * 2
            probes.append([(a + t, b) for t in across])
            beside.append([(c, b) for c in inner])
            probes.append([(b, a + t) for t in across])
            beside.append([(b, c) for c in inner])
    h, w = value.shape
    p = grid.to_image(np.concatenate([np.reshape(probes, (-1, 2)), np.reshape(beside, (-1, 2))]))
    xs = np.clip(np.round(p[:, 0]), 0, w - 1).astype(int)
    ys = np.clip(np.round(p[:, 1]), 0, h - 1).astype(int)
    v = value[ys, xs]
    gaps = v[:24 * 9].reshape(24, 9).min(axis=1)
    cells = v[24 * 9:].reshape(24, 2).min(axis=1)
    return float((gaps < settings_gap * cells).mean())


def framed_cells(value: np.ndarray, grid: Grid, ratio: float = 0.6) -> int:
    """How many of the nine cells look like a sticker in its frame of dark plastic: the brightness
    along the cell's border (the 60th percentile of 28 points, so glare or a finger across a gap
    does not count) is under `ratio` of the brightness in its middle. A lattice one cell off the
    face (a row on the table or a chequered cloth beside it) has stickers found on all its cells but
    only six cells framed."""
    t = np.linspace(-0.45, 0.45, 7)
    middle = np.array([(x, y) for x in (-0.2, 0.0, 0.2) for y in (-0.2, 0.0, 0.2)])
    border = np.concatenate([np.stack([t, np.full(7, e)], 1) for e in (-0.5, 0.5)]
                            + [np.stack([np.full(7, e), t], 1) for e in (-0.5, 0.5)])
    probe = np.concatenate([middle, border])
    cells = np.array([(a, b) for b in (-1, 0, 1) for a in (-1, 0, 1)], float)
    p = grid.to_image((cells[:, None, :] + probe[None]).reshape(-1, 2))
    h, w = value.shape
    xs = np.clip(np.round(p[:, 0]), 0, w - 1).astype(int)
    ys = np.clip(np.round(p[:, 1]), 0, h - 1).astype(int)
    v = value[ys, xs].reshape(9, len(probe))
    inner = np.maximum(np.median(v[:, :len(middle)], axis=1), 1.0)
    return int((np.percentile(v[:, len(middle):], 60, axis=1) < ratio * inner).sum())


def _sizes_fit(grid: Grid, cand: _Candidates, nearest: np.ndarray, distance: np.ndarray) -> bool:
    """Whether the stickers on the lattice are the size its cells say: a sticker covers 35–100 % of
    its cell (its area against the homography's local scale at the cell), not a quarter of it (a
    lattice two stickers wide) or more than all of it."""
    ratios = []
    for k, (a, b) in enumerate((a, b) for b in (-1, 0, 1) for a in (-1, 0, 1)):
        if distance[k] > 0.2 * math.sqrt(cand.areas[nearest[k]]):
            continue
        p = grid.to_image([(a - 0.5, b - 0.5), (a + 0.5, b - 0.5), (a + 0.5, b + 0.5), (a - 0.5, b + 0.5)])
        x, y = p[:, 0], p[:, 1]
        cell = abs(0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
        ratios.append(cand.areas[nearest[k]] / max(cell, 1e-9))
    return bool(ratios) and 0.35 <= float(np.median(ratios)) <= 1.05


def _continues(grid: Grid, cand: _Candidates, members: np.ndarray, settings: FinderSettings) -> bool:
    """Whether the lattice goes on beyond the 3×3 (a tiled wall or a chequered cloth, not a cube
    face): stickers of the same size right on three or more of the 16 lattice points around it."""
    ring = [(a, b) for a in range(-2, 3) for b in range(-2, 3) if max(abs(a), abs(b)) == 2]
    points = grid.to_image(ring)
    pitch = 0.5 * (np.linalg.norm(grid.to_image([(1, 0)]) - grid.to_image([(0, 0)]))
                   + np.linalg.norm(grid.to_image([(0, 1)]) - grid.to_image([(0, 0)])))
    size = float(np.median(cand.areas[members]))
    similar = (cand.areas > 0.7 * size) & (cand.areas < 1.45 * size)
    if not similar.any():
        return False
    d = np.linalg.norm(cand.centres[similar][None] - points[:, None], axis=2)
    return int((d.min(axis=1) < 0.4 * settings.tolerance * pitch).sum()) >= 3


def find_grids(image: np.ndarray, settings: FinderSettings = DEFAULT_FINDER, limit: int = 4) -> list[Grid]:
    """The lattices in an H×W×3 uint8 image that pass every test, best first (most stickers found
    plus cells framed by dark plastic, then darkest gaps, then largest), at most `limit` different
    ones; NoFaceFoundError when there is none.

    Beside the lattices found from sticker candidates, the best one shifted by a cell in each of the
    eight directions is tested too: a glare patch that hides a row of stickers while a chequered
    cloth or a paper lines up with the lattice beside the face makes the lattice one cell off, and
    the reader (which tries the others when the best makes no cube) needs the right one among them."""
    work, scale = working_copy(image)
    value = brightness(work)
    cand = _candidates(work, settings)
    order = np.argsort(-cand.areas)
    kept: list[tuple[tuple, Grid, set[int]]] = []
    tried: set[int] = set()       # stickers of lattices that passed: not seeds again
    refined: set[frozenset] = set()  # windows already refined (neighbouring seeds find the same)
    for seed in order:
        if int(seed) in tried:
            continue
        for members, lattice in _lattice_windows(int(seed), cand, settings):
            key = frozenset(members.tolist())
            if key in refined:
                continue
            refined.add(key)
            fit = _refine(members, lattice, cand, settings)
            if fit is not None:
                _consider(*fit, scale, value, cand, settings, kept, tried)
    if not kept:
        raise NoFaceFoundError("no 3×3 sticker grid found")
    kept.sort(key=lambda item: item[0], reverse=True)
    best = kept[0][1]
    work_hom = np.diag([scale, scale, 1.0]) @ best.homography
    for da, db in ((da, db) for da in (-1, 0, 1) for db in (-1, 0, 1) if da or db):
        shifted = work_hom @ np.array([[1, 0, da], [0, 1, db], [0, 0, 1]], float)
        cells = _cells_found(shifted, cand, settings)
        if len(cells) >= settings.min_stickers:
            _consider(shifted, cells, scale, value, cand, settings, kept, set())
    kept.sort(key=lambda item: item[0], reverse=True)
    return _distinct([grid for _key, grid, _on in kept])[:limit]


def _distinct(grids: list[Grid]) -> list[Grid]:
    """The grids in their order, each lattice once."""
    out: list[Grid] = []
    for grid in grids:
        if not any(_same_lattice(grid, other) for other in out):
            out.append(grid)
    return out


def _cells_found(hom: np.ndarray, cand: _Candidates, settings: FinderSettings) -> tuple[tuple[int, int], ...]:
    """The lattice cells (a, b) of a homography (lattice → working image) with a candidate on them."""
    grid = Grid(hom, ())
    targets = grid.cell_centres()
    pitch = 0.25 * (np.linalg.norm(targets[5] - targets[3]) + np.linalg.norm(targets[7] - targets[1]))
    d = np.linalg.norm(cand.centres[None] - targets[:, None], axis=2).min(axis=1)
    return tuple((k % 3 - 1, k // 3 - 1) for k in range(9) if d[k] < settings.tolerance * pitch)


def _same_lattice(a: Grid, b: Grid) -> bool:
    """Whether two grids put their nine cells at the same places (in any order)."""
    ca, cb = a.cell_centres(), b.cell_centres()
    pitch = float(np.linalg.norm(ca[4] - ca[3]))
    d = np.linalg.norm(ca[:, None] - cb[None], axis=2).min(axis=1)
    return bool((d < 0.3 * pitch).all())


def _consider(hom, cells, scale, value, cand, settings, kept, tried) -> None:
    """Test one lattice (in working pixels); keep it with its rank when it passes."""
    local = Grid(hom, cells)
    targets = local.cell_centres()
    d = np.linalg.norm(cand.centres[None] - targets[:, None], axis=2)
    pitch = float(np.linalg.norm(targets[4] - targets[3]))
    on = {int(k) for k in np.nonzero(d.min(axis=0) < 0.1 * pitch + 2)[0]}
    dark = gap_darkness(value, local)
    if (dark < settings.min_gaps or _continues(local, cand, d.argmin(axis=1), settings)
            or not _sizes_fit(local, cand, d.argmin(axis=1), d.min(axis=1))):
        return
    tried.update(on)  # a lattice that fails does not stop its stickers seeding another
    grid = _upright(Grid(np.diag([1 / scale, 1 / scale, 1.0]) @ hom, cells))
    kept.append(((len(cells) + framed_cells(value, local), dark, grid.size()), grid, on))


def find_grid(image: np.ndarray, settings: FinderSettings = DEFAULT_FINDER) -> Grid:
    """The best lattice in an H×W×3 uint8 image; NoFaceFoundError when there is none."""
    return find_grids(image, settings, limit=1)[0]


def _upright(grid: Grid) -> Grid:
    """The grid with its lattice's handedness that of the image: a face seen from the front keeps
    (a right, b down) as (x right, y down)."""
    jac = grid.to_image([(1, 0), (0, 1), (0, 0)])
    e1, e2 = jac[0] - jac[2], jac[1] - jac[2]
    if e1[0] * e2[1] - e1[1] * e2[0] < 0:
        swap = np.array([[0, 1, 0], [1, 0, 0], [0, 0, 1]], float)
        return Grid(grid.homography @ swap, tuple((b, a) for a, b in grid.found))
    return grid


def sample_grid(image: np.ndarray, grid: Grid, settings: FinderSettings = DEFAULT_FINDER) -> FaceSamples:
    """Linear RGB of the middle of each of the nine cells: the median of the darkest third of 81
    points, which glare (added white light) does not reach unless it covers two thirds of them."""
    h, w = image.shape[:2]
    steps = np.linspace(-settings.sample_half, settings.sample_half, 9)
    du, dv = np.meshgrid(steps, steps)
    offsets = np.stack([du.ravel(), dv.ravel()], axis=1)
    colours = np.zeros((9, 3))
    spread = np.zeros(9)
    parts = np.full((9, 2, 3), np.nan)
    for k, (b, a) in enumerate((b, a) for b in (-1, 0, 1) for a in (-1, 0, 1)):
        pts = grid.to_image(offsets + np.array([a, b]))
        xs = np.clip(np.round(pts[:, 0]).astype(int), 0, w - 1)
        ys = np.clip(np.round(pts[:, 1]).astype(int), 0, h - 1)
        inside = (pts[:, 0] >= 0) & (pts[:, 0] < w) & (pts[:, 1] >= 0) & (pts[:, 1] < h)
        px = srgb_to_linear(image[ys, xs, :3])
        if inside.mean() < 0.5:  # the cell is outside the picture
            colours[k] = 0.0
            spread[k] = np.inf
            continue
        px = px[inside]
        # Glare adds white light to part of a sticker: its true colour is in its darker points.
        lum = px.sum(axis=1)
        keep = px[lum <= np.percentile(lum, 35)]
        colours[k] = np.median(keep, axis=0)
        spread[k] = float(np.median(np.abs(keep - colours[k]).sum(axis=1)) / max(colours[k].sum(), 1e-3))
        parts[k] = point_groups(px)
    deviations = []
    up = grid.up_angle()
    for q in range(4):
        # The face turned q quarter turns clockwise in the grid has its up at up_angle + 90·q.
        deviations.append(abs((up + 90 * q + 180) % 360 - 180))
    return FaceSamples(grid, colours, spread, tuple(deviations), parts, rim_samples(image, grid, colours))


RIM_SIDES = (((-1.0, -1.5), (0.0, -1.0), (1.0, 0.0)),    # top: base of position 0, outward, along
             ((1.5, -1.0), (1.0, 0.0), (0.0, 1.0)),      # right
             ((1.0, 1.5), (0.0, 1.0), (-1.0, 0.0)),      # bottom
             ((-1.5, 1.0), (-1.0, 0.0), (0.0, -1.0)))    # left
"""The face's four sides clockwise from the top (as the grid reads), in lattice coordinates: where
the first of its three positions meets the rim, the outward direction and the direction along it
(clockwise), so that a quarter turn of the face is a shift of the twelve rim positions by three."""


def rim_samples(image: np.ndarray, grid: Grid, colours: np.ndarray, reach: float = 0.8,
                dark: float = 0.45) -> np.ndarray:
    """The colours (linear RGB) of the neighbouring faces' stickers seen just beyond the face's rim:
    12×3, the four sides clockwise from the top and three positions along each (see `RIM_SIDES`),
    NaN where no sticker is seen. A face seen at an angle shows the next faces' first rows beside
    its rim, foreshortened: along a ray out of the rim (up to `reach` pitches in the face's plane)
    the dark plastic of the edge comes first, then that row's sticker. Positions count only in
    pairs of neighbours that show a colour with a dark point between them (stickers in their frame,
    not a wall or a cloth behind the cube). Which way up a face is can rest on them when the
    cube alone does not settle it."""
    h, w = image.shape[:2]
    out = np.full((12, 3), np.nan)
    steps = np.linspace(-0.12, reach, 30)   # from the face's own dark border outwards
    bright = float(np.median(linear_to_srgb(np.clip(colours, 0, 1)).max(axis=1)))
    threshold = dark * bright

    def at(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p = grid.to_image(points)
        inside = (p[:, 0] >= 0) & (p[:, 0] < w) & (p[:, 1] >= 0) & (p[:, 1] < h)
        xs = np.clip(np.round(p[:, 0]).astype(int), 0, w - 1)
        ys = np.clip(np.round(p[:, 1]).astype(int), 0, h - 1)
        rgb = image[ys, xs, :3]
        return rgb, (rgb.max(axis=1) >= threshold) & inside, inside

    for side, (base, outward, along) in enumerate(RIM_SIDES):
        base, outward, along = np.array(base), np.array(outward), np.array(along)
        found: dict[int, np.ndarray] = {}
        depths: dict[int, float] = {}
        for position in range(3):
            rgb, lit, inside = at(base + position * along + steps[:, None] * outward)
            edge = int(np.argmin(lit))           # the dark edge: the face's border, the cube's edge
            if lit[edge] or steps[edge] > 0.12:
                continue
            start = edge + int(np.argmax(lit[edge:]))   # the first lit point beyond it
            if not lit[start] or steps[start] > 0.45:
                continue
            stop = start + int(np.argmin(lit[start:])) if not lit[start:].all() else len(lit)
            if stop - start < 2 or not inside[:stop + 1].all():
                continue
            found[position] = np.median(srgb_to_linear(rgb[start:stop]), axis=0)
            depths[position] = steps[start]
        # Two neighbouring positions at least, with dark plastic between them: looked for along the
        # side between the two, just beyond the edge (farther out the neighbouring face recedes in
        # perspective and its gaps drift from the face's lattice).
        seen = set()
        for pair in (0, 1):
            if pair in found and pair + 1 in found:
                depth = max(depths[pair], depths[pair + 1]) + 0.04
                between = np.linspace(pair + 0.25, pair + 0.75, 9)
                _rgb, lit, inside = at(base + between[:, None] * along + depth * outward)
                if inside.all() and not lit.all():
                    seen.update((pair, pair + 1))
        for position in seen:
            out[3 * side + position] = found[position]
    return out


def point_groups(points: np.ndarray, smallest: float = 0.2, rounds: int = 6) -> np.ndarray:
    """The colours (per-channel medians, linear RGB) of the two groups of a cell's points that
    2-means finds, largest first, a group under `smallest` of the points as NaN: a finger or glare
    over part of a sticker leaves its own colour in the other group, which the reader may use when
    the sticker as a whole is not one colour. Groups are found in sRGB-like units (the square root
    of linear), where a dark finger and a bright sticker are as far apart as the eye sees them."""
    x = np.sqrt(np.clip(points, 0, None))
    out = np.full((2, 3), np.nan)
    if len(x) < 2:
        return out
    first = x[np.argmax(np.linalg.norm(x - x.mean(axis=0), axis=1))]
    second = x[np.argmax(np.linalg.norm(x - first, axis=1))]
    centres = np.stack([first, second])
    for _round in range(rounds):
        member = np.linalg.norm(x[:, None] - centres[None], axis=2).argmin(axis=1)
        centres = np.stack([x[member == g].mean(axis=0) if (member == g).any() else centres[g] for g in (0, 1)])
    sizes = np.bincount(member, minlength=2)
    for slot, g in enumerate(np.argsort(-sizes, kind="stable")):
        if sizes[g] >= smallest * len(x):
            out[slot] = np.median(points[member == g], axis=0)
    return out


def read_face_photo(image: np.ndarray, settings: FinderSettings = DEFAULT_FINDER) -> FaceSamples:
    """Find the face in a photo and sample its stickers."""
    return sample_grid(image, find_grid(image, settings), settings)


def read_face_candidates(image: np.ndarray, settings: FinderSettings = DEFAULT_FINDER,
                         limit: int = 4) -> list[FaceSamples]:
    """The samples of every lattice `find_grids` keeps, best first (the reader falls back on the
    others when the best makes no consistent cube: a chequered cloth can pass for a face)."""
    return [sample_grid(image, g, settings) for g in find_grids(image, settings, limit)]


def overlay(image: np.ndarray, grid: Grid | None, quarter_turns: int = 0, letters: str | None = None,
            confidence=None, doubtful=()) -> np.ndarray:
    """The image with what the reader saw drawn on it: the face's outline and cells (green where a
    sticker was detected, yellow where the cell was only inferred), the letter read on each sticker
    with its confidence, and a red ring on each sticker in doubt. `letters`, `confidence` and
    `doubtful` (indices 0..8) are in the face's reading order after `quarter_turns`."""
    from PIL import Image, ImageDraw, ImageFont

    picture = Image.fromarray(np.ascontiguousarray(image[:, :, :3]))
    draw = ImageDraw.Draw(picture)
    width = max(2, round(min(picture.size) / 250))
    font = ImageFont.load_default(size=max(12, round(min(picture.size) / 30)))
    if grid is None:
        draw.rectangle([0, 0, picture.size[0] - 1, picture.size[1] - 1], outline=(255, 0, 0), width=3 * width)
        draw.text((10, 10), "no face found", fill=(255, 0, 0), font=font)
        return np.asarray(picture)
    draw.polygon([tuple(p) for p in grid.outline()], outline=(0, 255, 255), width=width)
    order = rotation_order(quarter_turns)   # reading index i sits in grid cell order[i]
    cells = grid.cell_centres()
    pitch = float(np.linalg.norm(cells[1] - cells[0]))
    found = set(grid.found)
    for i in range(9):
        cell = int(order[i])
        x, y = cells[cell]
        a, b = cell % 3 - 1, cell // 3 - 1
        colour = (0, 255, 0) if (a, b) in found else (255, 255, 0)
        r = 0.12 * pitch
        draw.ellipse([x - r, y - r, x + r, y + r], outline=colour, width=width)
        if i in doubtful:
            R = 0.4 * pitch
            draw.ellipse([x - R, y - R, x + R, y + R], outline=(255, 0, 0), width=2 * width)
        if letters is not None:
            label = letters[i] + ("" if confidence is None else f" {float(confidence[i]):.2f}")
            draw.text((x + r + 2, y - r), label, fill=(255, 255, 255), stroke_width=2, stroke_fill=(0, 0, 0),
                      font=font)
    top = grid.to_image([tuple(np.array([[0, -1.5]]) @ np.linalg.matrix_power(np.array([[0, -1], [1, 0]]),
                                                                               quarter_turns % 4).T)[0]])[0]
    draw.text(tuple(top), "top", fill=(0, 255, 255), stroke_width=2, stroke_fill=(0, 0, 0), font=font)
    return np.asarray(picture)

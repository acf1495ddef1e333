"""Reading a cube's stickers from six face images (photos or simulator crops).

docs/inspect.md describes the method and its limits. In short:

1. each image is searched for the face's 3×3 sticker lattice and its nine stickers are sampled
   (`rubikbot.sensing.photo`);
2. every photo gets its own white balance and exposure, estimated with the other photos: the
   sticker colours are shared by all six, so each photo's gain is the median ratio of its stickers
   to the colour of their class, and the white class (the least saturated centre) is made neutral;
3. colours are compared in CIELAB with a model of each class (mean and spread); a sticker partly
   covered is priced by the part of it that is one colour, and a centre washed out by glare is kept
   from handing its class to another colour;
4. each face's reading orientation is the one of its four quarter turns that makes the most real
   pieces with the other faces; ties go to the orientation nearest the image's own up;
5. the stickers are assigned jointly, piece by piece: each corner and edge position gets the cube's
   real piece and twist that fits its stickers best, every piece used once (so each colour appears
   nine times), with corner twist, edge flip and permutation parity made consistent;
6. each sticker's confidence is how much better the chosen reading fits than the best one with that
   sticker changed; a sticker under `min_confidence`, one too dark to see, or a face that can be
   read in two orientations is an error naming the face and sticker, never a guess.

Images are numpy arrays H×W×3 (or ×4) of uint8. `load_image` reads any file Pillow reads (JPEG,
PNG, WebP, TIFF, BMP, PPM …, with the EXIF orientation applied) and `.npy` arrays; `save_png` writes
a PNG through Pillow.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from rubikbot.cube import CENTRE_FACELETS, CORNER_FACELETS, CORNERS, EDGE_FACELETS, EDGES, FACES, Cube, \
    InvalidCubeError, permutation_parity
from rubikbot.sensing import photo


class UnreadableFaceletError(InvalidCubeError):
    """One or more stickers could not be classified; `facelets` names them (e.g. ["F7"])."""

    code = "unreadable"

    def __init__(self, message: str, facelets: list[str]) -> None:
        super().__init__(message)
        self.facelets = facelets
        self.turns: dict[str, int] = {}


class ImageError(ValueError):
    """An image file that cannot be read (format, size). `face` names the face whose image it is,
    when known (set by `read_faces`)."""

    face: str | None = None


class FaceNotFoundError(ValueError):
    """No cube face was found in an image; `face` names the face whose image it is."""

    def __init__(self, message: str, face: str | None = None) -> None:
        super().__init__(message)
        self.face = face


@dataclass(frozen=True)
class VisionSettings:
    """Thresholds of the reader."""

    min_brightness: float = 0.05     # a sticker darker than this (linear, after exposure) is hidden
    min_confidence: float = 0.9      # a sticker read with less confidence is an error
    looks_within: float = 3.0        # a sticker this close (class spreads) to a class looks like it ...
    max_distance: float = 8.0        # ... and contradicts a reading that puts it this far from its class
    max_contradicted: int = 5        # this many contradicting stickers refuse the reading
    max_spread: float = 0.6         # a sticker whose points vary more than this (relative) is mixed
    lightness_weight: float = 0.4    # weight of L* next to a*, b*
    min_sigma: float = 2.5           # floor of a class's spread in CIELAB units
    upright_within: float = 35.0     # a face this close to the picture's up is read as shown when it is ambiguous
    orientation_margin: float = 3.0  # −log likelihood by which the chosen face turns must beat any other
    max_cast_drift: float = 0.15     # how far one photo's colour balance may differ from the others'
    unlike_any: float = 6.0          # a sticker this far (class spreads) from every class ...
    unlike_units: float = 25.0       # ... and this far in (weighted) CIELAB units is no sticker colour
    outlier: float = 8.0             # class spreads beyond which a sticker's colour costs no more (glare)
    centre_outlier: float = 4.0      # a centre this far (class spreads) from its class may have lost its class
    finder: photo.FinderSettings = field(default_factory=photo.FinderSettings)


DEFAULT = VisionSettings()


@dataclass(frozen=True)
class Reading:
    """The result of reading six faces."""

    facelets: str                    # in face letters URFDLB, validated
    samples: np.ndarray              # 54×3 sRGB (0..255) of each sticker after white balance
    distances: np.ndarray            # 54: CIELAB distance of each sticker to its class, in class spreads
    margins: np.ndarray              # 54: second-nearest / nearest distance
    confidence: np.ndarray = field(default_factory=lambda: np.ones(54))  # 54: 0..1 per sticker
    grids: dict = field(default_factory=dict)        # face → photo.Grid where the stickers were found
    turns: dict = field(default_factory=dict)        # face → quarter turns applied to the grid's reading
    inferred: tuple[str, ...] = ()   # stickers no photo showed (too dark, covered): read from the rest of the cube
    partly_seen: tuple[str, ...] = ()  # stickers partly covered, read from the part that is one colour
    warnings: tuple[str, ...] = ()   # what the reading rests on besides the photos (a face's way up, a second grid)


def facelet_name(k: int) -> str:
    return f"{FACES[k // 9]}{k % 9 + 1}"


def _names(ks) -> str:
    return ", ".join(facelet_name(k) for k in ks)


# ------------------------------------------------------------------------------------------------
# Colour


_RGB_TO_XYZ = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])


def lab(linear_rgb: np.ndarray) -> np.ndarray:
    """CIELAB (D65) of linear sRGB values (n×3)."""
    xyz = np.asarray(linear_rgb, float) @ _RGB_TO_XYZ.T / np.array([0.9505, 1.0, 1.089])
    f = np.where(xyz > (6 / 29) ** 3, np.cbrt(np.maximum(xyz, 0)), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[:, 1] - 16, 500 * (f[:, 0] - f[:, 1]), 200 * (f[:, 1] - f[:, 2])], axis=1)


def _chromaticity(rgb: np.ndarray) -> np.ndarray:
    """Exposure-free features: (r, g, b) / (r + g + b) and a third of the saturation."""
    total = rgb.sum(axis=1, keepdims=True)
    sat = (rgb.max(axis=1) - rgb.min(axis=1)) / np.maximum(rgb.max(axis=1), 1e-9)
    return np.hstack([rgb / np.maximum(total, 1e-9), 0.35 * sat[:, None]])


@dataclass(frozen=True)
class _ColourModel:
    balanced: np.ndarray   # 54×3 linear RGB after each photo's gain
    costs: np.ndarray      # 54×6: squared distance to each class in class spreads, halved (−log likelihood)
    distance: np.ndarray   # 54×6: distance in class spreads
    unlike: np.ndarray     # 54: far from every class (left to the cube, like an unseen sticker)
    partly: np.ndarray     # 54: not one colour as a whole, priced by the part of it that is a sticker colour
    gains: np.ndarray      # photos×3: each photo's linear RGB divisor
    white_point: np.ndarray  # 3: the divisor that makes the white class neutral
    means: np.ndarray      # 6×3: each class's mean (L* weighted CIELAB)
    sigma: np.ndarray      # 6: each class's spread
    lightness_weight: float

    def distance_of(self, colours: np.ndarray, photo_index: int) -> np.ndarray:
        """n×6: the distance (class spreads) of linear RGB colours seen in one photo from each class."""
        f = lab(np.maximum(np.asarray(colours, float), 1e-4) / self.gains[photo_index] / self.white_point)
        f = f * np.array([self.lightness_weight, 1.0, 1.0])
        return np.linalg.norm(f[:, None, :] - self.means[None], axis=2) / self.sigma[None]


def _colour_model(samples: np.ndarray, photo_of: np.ndarray, settings: VisionSettings,
                  unknown: np.ndarray | None = None, parts: np.ndarray | None = None) -> _ColourModel:
    """Per-photo gains, white balance and the six class models, estimated together.

    Stickers marked `unknown` (too dark or not one colour) take no part in the estimates, and cost
    the same whatever colour they are given: the cube's other stickers decide them. One that is
    unknown or unlike every class but has a part (`parts`: 54×2×3 linear RGB of two groups of its
    points, NaN where none) that looks like a class — a finger over half a sticker — costs, per
    class, what its best part costs, so the part that is sticker says what it can."""
    x = np.maximum(np.asarray(samples, float), 1e-4)
    known = np.ones(len(x), bool) if unknown is None else ~np.asarray(unknown, bool)
    centres = np.array(CENTRE_FACELETS)
    balance = _unswapped(x, photo_of, known, settings, _balance(x, photo_of, known, settings))
    gains, labels, white = balance.gains, balance.labels, balance.white
    y = x / gains[photo_of]
    white_point = _white_point(y, labels, white, known)
    y = y / white_point
    colours = lab(y)
    f = colours * np.array([settings.lightness_weight, 1.0, 1.0])
    unlike = np.zeros(len(x), bool)

    def unlike_all(distance: np.ndarray, sigma: np.ndarray) -> np.ndarray:
        return (distance.min(axis=-1) > settings.unlike_any) & ((distance * sigma).min(axis=-1) > settings.unlike_units)

    for _pass in range(2):
        # A sticker far from every class (a finger or a reflection over it, not a sticker colour)
        # is left out like an unseen one: the second pass fits the classes without it.
        means, sigma = _class_stats(colours, labels, known & ~unlike, settings)
        d = np.linalg.norm(f[:, None, :] - means[None], axis=2) / sigma[None]
        unlike = known & unlike_all(d, sigma)
        unlike[centres] = False
    costs = _class_costs(d, sigma, settings)
    free = ~known | unlike
    partly = np.zeros(len(x), bool)
    # The model prices the parts below; its arrays (costs, d, unlike, partly) are then completed in place.
    model = _ColourModel(y, costs, d, unlike, partly, gains, white_point, means, sigma, settings.lightness_weight)
    if parts is not None:
        for k in np.nonzero(free & np.isfinite(parts).all(axis=2).any(axis=1))[0]:
            dp = model.distance_of(parts[k][np.isfinite(parts[k]).all(axis=1)], int(photo_of[k]))
            dp = dp[~unlike_all(dp, sigma)]
            if len(dp):
                partly[k] = True
                d[k] = dp.min(axis=0)
                costs[k] = _class_costs(d[k], sigma, settings)
    free &= ~partly
    unlike &= ~partly
    d[free] = 0.0
    costs[free] = 0.0
    costs[centres] = np.where(np.eye(6, dtype=bool), 0.0, np.inf)
    return model


def _class_costs(distance: np.ndarray, sigma: np.ndarray, settings: VisionSettings) -> np.ndarray:
    """−log likelihood of a Gaussian per class (3 dimensions) mixed with a flat floor `outlier`
    spreads out: one sticker spoilt by glare costs its true colour no more than that floor, so it
    cannot outweigh the stickers around it and turn two pieces over."""
    floor = 0.5 * settings.outlier ** 2 + 3 * math.log(settings.min_sigma)
    return -np.logaddexp(-(0.5 * distance ** 2 + 3 * np.log(sigma)), -floor)


@dataclass(frozen=True)
class _Balance:
    gains: np.ndarray      # photos×3: each photo's exposure and colour balance (linear RGB divisor)
    labels: np.ndarray     # 54: each sticker's class, nine per class
    white: int             # the white class


def _balance(x: np.ndarray, photo_of: np.ndarray, known: np.ndarray, settings: VisionSettings,
             labels: np.ndarray | None = None, white: int | None = None) -> _Balance:
    """Per-photo gains and the stickers' classes, estimated in turn (five rounds). Without
    `labels` the first labels come from chromaticity against the centres."""
    n_photos = int(photo_of.max()) + 1
    gains = np.ones((n_photos, 3))
    centres = np.array(CENTRE_FACELETS)
    for _round in range(5):
        y = x / gains[photo_of]
        if labels is None:
            # The white class: the centre whose colour is least saturated. The first labels come from
            # chromaticity and saturation alone, which do not change with a photo's exposure.
            c = y[centres]
            white = int(np.argmax(c.min(axis=1) / c.max(axis=1)))
            f = _chromaticity(y / y[centres[white]])
            d = np.linalg.norm(f[:, None, :] - f[centres][None], axis=2)
        else:
            colours = lab(y / _white_point(y, labels, white, known))
            means, sigma = _class_stats(colours, labels, known, settings)
            f = colours * np.array([settings.lightness_weight, 1.0, 1.0])
            d = np.linalg.norm(f[:, None, :] - means[None], axis=2) / sigma[None]
        labels = balanced_labels(d, centres, known)
        # Each photo's gain: the median ratio of its stickers to their class's colour (linear RGB):
        # exposure freely, colour within ±max_cast_drift of the other photos (one room, one light).
        ref = np.array([np.median(y[known & (labels == c)], axis=0) for c in range(6)])
        ratio = np.log(y / np.maximum(ref[labels], 1e-4))
        for p in range(n_photos):
            gains[p] *= np.exp(np.median(ratio[known & (photo_of == p)], axis=0))
        log_gains = np.log(gains)
        exposure = log_gains.mean(axis=1, keepdims=True)
        cast = log_gains - exposure
        cast = cast - cast.mean(axis=0)
        limit = math.log(1 + settings.max_cast_drift)
        gains = np.exp(exposure + np.clip(cast, -limit, limit) + (log_gains - exposure - cast).mean(axis=0))
        gains /= np.exp(np.log(gains).mean(axis=0))
    return _Balance(gains, labels, white)


def _fit(x: np.ndarray, photo_of: np.ndarray, known: np.ndarray, settings: VisionSettings,
         balance: _Balance) -> tuple[float, np.ndarray]:
    """How well a balance explains the stickers: the total cost of every known sticker (centres
    too) in its class, and each centre's distance from each class (6×6, in class spreads)."""
    y = x / balance.gains[photo_of]
    colours = lab(y / _white_point(y, balance.labels, balance.white, known))
    means, sigma = _class_stats(colours, balance.labels, known, settings)
    f = colours * np.array([settings.lightness_weight, 1.0, 1.0])
    own = np.linalg.norm(f - means[balance.labels], axis=1) / sigma[balance.labels]
    cost = _class_costs(own, sigma[balance.labels], settings)
    centres = f[list(CENTRE_FACELETS)]
    return float(cost[known].sum()), np.linalg.norm(centres[:, None] - means[None], axis=2) / sigma[None]


def _unswapped(x: np.ndarray, photo_of: np.ndarray, known: np.ndarray, settings: VisionSettings,
               balance: _Balance) -> _Balance:
    """The balance, or a better one with two classes' stickers exchanged. The centres name the
    classes, so glare over most of a centre (red washed to pink) can hand its class's stickers to
    the next colour's centre and that colour's to it, a labelling that then holds itself up with
    two centres far from their classes. When a centre lies far from its own class, each exchange of
    its class's stickers with another's is fitted again, and one is taken only if it leaves fewer
    centres far from their classes (the true labelling leaves the washed centre alone an outlier),
    the one of least total cost among those. The exchanges tried are those of the two centres
    farthest from their classes, each with the two classes nearest its colour."""
    def rank(total: float, centre_distance: np.ndarray) -> tuple[int, float]:
        return int((np.diag(centre_distance) > settings.centre_outlier).sum()), total

    total, centre_distance = _fit(x, photo_of, known, settings, balance)
    best, best_rank = balance, rank(total, centre_distance)
    base_outliers = best_rank[0]
    centre = np.isin(np.arange(len(x)), CENTRE_FACELETS)
    own = np.diag(centre_distance)
    for a in [a for a in np.argsort(-own)[:2] if own[a] > settings.centre_outlier]:
        for b in [b for b in np.argsort(centre_distance[a]) if b != a][:2]:
            labels = balance.labels.copy()
            labels[(balance.labels == a) & ~centre] = b
            labels[(balance.labels == b) & ~centre] = a
            other = _balance(x, photo_of, known, settings, labels, balance.white)
            other_rank = rank(*_fit(x, photo_of, known, settings, other))
            if other_rank[0] < base_outliers and other_rank < best_rank:
                best, best_rank = other, other_rank
    return best


def balanced_labels(distance: np.ndarray, centres: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Each sticker's class with every class given nine stickers, its centre among them, at the
    least total squared distance (a transportation problem: 54 stickers to 6 classes of nine).
    Nearest-class labels would let one wide class take stickers of its neighbours and widen
    further. Unknown stickers cost the same in every class."""
    cost = np.where(known[:, None], np.asarray(distance, float), 0.0) ** 2
    cost[centres] = np.inf
    for c, k in enumerate(centres):
        cost[k, c] = 0.0
    return np.array(transport(cost.tolist(), len(distance) // cost.shape[1]), dtype=int)


def transport(cost: list[list[float]], capacity: int) -> list[int]:
    """The class of each item, every class taking exactly `capacity` items (items = classes ×
    capacity), at the least total `cost[item][class]`.

    Each item starts in its cheapest class; then, while a class holds too many, the cheapest way to
    move one item's worth of excess to a class with room is taken: a shortest path over the
    classes, where the step a → b costs the least over a's items j of cost[j][b] − cost[j][a] (j
    moves). Every item starting at its own minimum, no cycle of steps costs less than nothing,
    and each shortest move keeps it so (successive shortest paths for a minimum-cost flow): the
    result is optimal. With six classes a move is ~36 step costs and a Bellman-Ford of six nodes,
    where the Hungarian method on 54 × 54 places took ~5 ms."""
    n_classes = len(cost[0])
    labels = [min(range(n_classes), key=row.__getitem__) for row in cost]
    members: list[list[int]] = [[] for _ in range(n_classes)]
    for item, c in enumerate(labels):
        members[c].append(item)
    inf = math.inf
    # Steps shorter by less than this are no shorter: rounding must not make a cycle of moves
    # look profitable.
    tolerance = 1e-9 * max([1.0] + [abs(x) for row in cost for x in row if x < inf])
    while True:
        over = [c for c in range(n_classes) if len(members[c]) > capacity]
        if not over:
            return labels
        step = [[inf] * n_classes for _ in range(n_classes)]
        mover = [[-1] * n_classes for _ in range(n_classes)]
        for a in range(n_classes):
            for j in members[a]:
                row = cost[j]
                here = row[a]
                for b in range(n_classes):
                    if b != a and row[b] - here < step[a][b]:
                        step[a][b] = row[b] - here
                        mover[a][b] = j
        # Shortest paths from every over-full class at once (Bellman-Ford: six nodes, no
        # negative cycle).
        dist = [0.0 if c in over else inf for c in range(n_classes)]
        before = [-1] * n_classes
        for _ in range(n_classes - 1):
            changed = False
            for a in range(n_classes):
                if dist[a] == inf:
                    continue
                for b in range(n_classes):
                    if dist[a] + step[a][b] < dist[b] - tolerance:
                        dist[b] = dist[a] + step[a][b]
                        before[b] = a
                        changed = True
            if not changed:
                break
        room = [c for c in range(n_classes) if len(members[c]) < capacity and dist[c] < inf]
        if not room:
            raise ValueError("no assignment of finite cost")
        b = min(room, key=dist.__getitem__)
        on_path = {b}
        while before[b] >= 0:            # back to the over-full class the path starts at
            a = before[b]
            if a in on_path:
                raise ArithmeticError("a cycle of moves that costs less than nothing: costs not finite")
            on_path.add(a)
            j = mover[a][b]
            members[a].remove(j)
            members[b].append(j)
            labels[j] = b
            b = a


def _white_point(y: np.ndarray, labels: np.ndarray, white: int, known: np.ndarray) -> np.ndarray:
    """The linear RGB that the white class is divided by to make it neutral (at 85 % reflectance)."""
    return np.median(y[known & (labels == white)], axis=0) / 0.85


def _class_stats(colours_lab: np.ndarray, labels: np.ndarray, known: np.ndarray,
                 settings: VisionSettings) -> tuple[np.ndarray, np.ndarray]:
    """Each class's mean (L* weighted) and spread over its known stickers, robustly: the spread is
    the RMS distance a Gaussian with the members' median distance from their median would have
    (a glare-spoilt sticker labelled into a class would otherwise widen it until it swallows a
    neighbouring colour: orange taking red), floored; the mean is that of the members within three
    spreads of the median."""
    f = colours_lab * np.array([settings.lightness_weight, 1.0, 1.0])
    means, sigma = np.zeros((6, 3)), np.zeros(6)
    for c in range(6):
        members = f[known & (labels == c)]
        middle = np.median(members, axis=0)
        dist = np.linalg.norm(members - middle, axis=1)
        sigma[c] = max(_RMS_PER_MEDIAN * float(np.median(dist)), settings.min_sigma)
        means[c] = members[dist <= 3 * sigma[c]].mean(axis=0)
    return means, sigma


_RMS_PER_MEDIAN = 1.126
"""RMS over median of the distance of a 3-D Gaussian from its mean (√3 / 1.538)."""


# ------------------------------------------------------------------------------------------------
# Joint assignment of pieces


def hungarian(cost: np.ndarray) -> np.ndarray:
    """The column assigned to each row of a square cost matrix, minimising the total (O(n³))."""
    n = cost.shape[0]
    big = 1e18
    c = np.where(np.isfinite(cost), cost, big)
    u, v = np.zeros(n + 1), np.zeros(n + 1)
    match = np.zeros(n + 1, dtype=int)  # match[column] = row (1-based), 0 = free
    for i in range(1, n + 1):
        match[0] = i
        j0 = 0
        minv = np.full(n + 1, np.inf)
        used = np.zeros(n + 1, dtype=bool)
        way = np.zeros(n + 1, dtype=int)
        while True:
            used[j0] = True
            i0 = match[j0]
            cur = c[i0 - 1] - u[i0] - v[1:]
            free = ~used[1:]
            better = free & (cur < minv[1:])
            minv[1:][better] = cur[better]
            way[1:][better] = j0
            cand = np.where(free, minv[1:], np.inf)
            j1 = int(np.argmin(cand)) + 1
            delta = cand[j1 - 1]
            u[match[used]] += delta
            v[used] -= delta
            minv[1:][free] -= delta
            j0 = j1
            if match[j0] == 0:
                break
        while j0:
            j1 = way[j0]
            match[j0] = match[j1]
            j0 = j1
    out = np.zeros(n, dtype=int)
    for j in range(1, n + 1):
        out[match[j] - 1] = j - 1
    return out


def _piece_costs(costs: np.ndarray, facelet_sets, names, turns: int) -> np.ndarray:
    """cost[i, j, o]: position i holding piece j with orientation o (colour n on facelet (n+o) mod k)."""
    classes = [[FACES.index(ch) for ch in name] for name in names]
    n = len(names)
    out = np.zeros((n, n, turns))
    for i, pos in enumerate(facelet_sets):
        for j in range(n):
            for o in range(turns):
                out[i, j, o] = sum(costs[pos[(m + o) % turns], classes[j][m]] for m in range(turns))
    return out


@dataclass(frozen=True)
class _Pieces:
    perm: np.ndarray
    orient: np.ndarray
    total: float


def _assign(pc: np.ndarray, modulus: int, forbid: tuple[int, int, int] | None = None) -> _Pieces:
    """Cheapest assignment of pieces to positions with orientations summing to 0 mod `modulus`.

    `forbid` = (position, piece, orientation) excluded (for the second-best reading)."""
    pc = pc.copy()
    if forbid is not None:
        pc[forbid] = np.inf
    best_o = pc.argmin(axis=2)
    best = pc.min(axis=2)
    perm = hungarian(best)
    n = len(perm)
    orient = best_o[np.arange(n), perm]
    total = float(best[np.arange(n), perm].sum())
    excess = int(orient.sum()) % modulus
    if excess:
        # Re-orient the one position where that costs least (orientation summing right).
        options = []
        for i in range(n):
            o = (orient[i] - excess) % modulus
            options.append(pc[i, perm[i], o] - pc[i, perm[i], orient[i]])
        i = int(np.argmin(options))
        total += options[i]
        orient = orient.copy()
        orient[i] = (orient[i] - excess) % modulus
    return _Pieces(perm, orient, total)


def _swap_cheapest(pc: np.ndarray, pieces: _Pieces, modulus: int) -> _Pieces:
    """The cheapest reading that exchanges the pieces of two positions (flips permutation parity)."""
    best = None
    n = len(pieces.perm)
    for a in range(n):
        for b in range(a + 1, n):
            ja, jb = pieces.perm[b], pieces.perm[a]
            for oa in range(modulus):
                ob = (pieces.orient[a] + pieces.orient[b] - oa) % modulus  # keep the orientation sum
                delta = (pc[a, ja, oa] + pc[b, jb, ob] - pc[a, pieces.perm[a], pieces.orient[a]]
                         - pc[b, pieces.perm[b], pieces.orient[b]])
                if best is None or delta < best[0]:
                    best = (delta, a, b, oa, ob)
    delta, a, b, oa, ob = best
    perm, orient = pieces.perm.copy(), pieces.orient.copy()
    perm[a], perm[b] = perm[b], perm[a]
    orient[a], orient[b] = oa, ob
    return _Pieces(perm, orient, pieces.total + delta)


def _solve_pieces(costs: np.ndarray) -> tuple[_Pieces, _Pieces, float]:
    """The cheapest valid cube (corners, edges, total cost) for a 54×6 sticker cost matrix."""
    cc = _piece_costs(costs, CORNER_FACELETS, CORNERS, 3)
    ec = _piece_costs(costs, EDGE_FACELETS, EDGES, 2)
    corners, edges = _assign(cc, 3), _assign(ec, 2)
    if permutation_parity(corners.perm.tolist()) != permutation_parity(edges.perm.tolist()):
        fix_c, fix_e = _swap_cheapest(cc, corners, 3), _swap_cheapest(ec, edges, 2)
        if fix_c.total - corners.total <= fix_e.total - edges.total:
            corners = fix_c
        else:
            edges = fix_e
    return corners, edges, corners.total + edges.total


def _facelets_of(corners: _Pieces, edges: _Pieces) -> str:
    cube = Cube.from_cubies(corners.perm.tolist(), corners.orient.tolist(), edges.perm.tolist(),
                            edges.orient.tolist())
    return cube.facelets


def _forced_deltas(cost: np.ndarray, perm: np.ndarray) -> np.ndarray:
    """delta[i, r]: extra cost of the best assignment in which row i takes row r's column, given the
    optimal assignment `perm` of a square cost matrix (an alternating cycle through the rows:
    its cheapest completion is a shortest path, found by Floyd–Warshall)."""
    n = len(perm)
    own = cost[np.arange(n), perm]
    w = cost[:, perm] - own[:, None]            # w[r, r2]: row r takes row r2's column
    dist = w.copy()
    np.fill_diagonal(dist, 0.0)
    for k in range(n):
        dist = np.minimum(dist, dist[:, k:k + 1] + dist[k:k + 1, :])
    # Row i takes r's column; r then needs a path of takings back to i's column: dist[r, i].
    out = w + dist.T
    np.fill_diagonal(out, 0.0)
    return out


def _sticker_alternatives(costs: np.ndarray, facelets: str) -> np.ndarray:
    """For each sticker, the cost of the best reading in which it has another colour, minus the cost
    of the best reading (both without the twist, flip and parity rules, so the gap is a lower bound)."""
    out = np.full(54, np.inf)
    for sets, names, turns in ((CORNER_FACELETS, CORNERS, 3), (EDGE_FACELETS, EDGES, 2)):
        pc = _piece_costs(costs, sets, names, turns)
        best = pc.min(axis=2)
        perm = hungarian(np.where(np.isfinite(best), best, 1e9))
        deltas = _forced_deltas(np.where(np.isfinite(best), best, 1e9), perm)
        holder = np.argsort(perm)                  # holder[j]: the row that holds piece j
        for i, pos in enumerate(sets):
            for j in range(len(names)):
                for o in range(turns):
                    colours = _piece_colours(names, j, o, turns)
                    changed = [pos[m] for m in range(turns) if colours[m] != facelets[pos[m]]]
                    if not changed or not np.isfinite(pc[i, j, o]):
                        continue
                    alt = deltas[i, holder[j]] + pc[i, j, o] - best[i, j]
                    for k in changed:
                        out[k] = min(out[k], alt)
    return out


def _spread_axes(table: np.ndarray, faces: list[int]) -> np.ndarray:
    """A table over the quarter turns of `faces` as an array over all six faces' turns."""
    order = np.argsort(faces)
    shape = [1] * 6
    for f in faces:
        shape[f] = 4
    return table.transpose(order).reshape(shape)


def _piece_colours(names, j: int, o: int, turns: int) -> list[str]:
    """The colour on each facelet of a position holding piece j with orientation o."""
    return [names[j][(m - o) % turns] for m in range(turns)]


def _orientation_costs(costs: np.ndarray, deviations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For all 4⁶ combinations of face quarter turns: (cost of the best piece at every corner and edge
    position, each chosen on its own; total deviation from the images' up).

    `costs` is 54×6 sticker costs with each face's cells in its grid's own order; `deviations` 6×4."""
    orders = [photo.rotation_order(q) for q in range(4)]
    oriented = np.array([[costs[9 * f:9 * f + 9][orders[q]] for q in range(4)] for f in range(6)])  # 6×4×9×6
    total = np.zeros((4,) * 6)
    for sets, names, turns in ((CORNER_FACELETS, CORNERS, 3), (EDGE_FACELETS, EDGES, 2)):
        options = [[[FACES.index(ch) for ch in _piece_colours(names, j, o, turns)] for o in range(turns)]
                   for j in range(len(names))]
        options = np.array(options).reshape(-1, turns)  # every (piece, orientation): colour per facelet
        for pos in sets:
            faces = [k // 9 for k in pos]
            # per facelet m: cost[q_m, option] of its colour in the option
            per = [oriented[faces[m], :, pos[m] % 9][:, options[:, m]] for m in range(turns)]  # 4×n each
            if turns == 3:
                cube = per[0][:, None, None, :] + per[1][None, :, None, :] + per[2][None, None, :, :]
                table = cube.min(axis=3)
            else:
                table = (per[0][:, None, :] + per[1][None, :, :]).min(axis=2)
            total = total + _spread_axes(table, faces)
    dev = np.zeros((4,) * 6)
    for f in range(6):
        shape = [1] * 6
        shape[f] = 4
        dev = dev + np.asarray(deviations[f]).reshape(shape)
    return total, dev


def classify(samples: np.ndarray, settings: VisionSettings = DEFAULT, spread: np.ndarray | None = None,
             parts: np.ndarray | None = None) -> Reading:
    """Classify 54 sticker samples (Kociemba order, linear RGB 0..1 or sRGB 0..255) into faces
    jointly; raise rather than guess. The faces' orientations are taken as given. `spread` and
    `parts` (54×2×3 linear RGB, NaN where none) are what `photo.sample_grid` measures besides the
    colour."""
    samples = np.asarray(samples, dtype=float)
    if samples.shape != (54, 3):
        raise ValueError(f"expected 54×3 samples, got {samples.shape}")
    if parts is not None and np.shape(parts) != (54, 2, 3):
        raise ValueError(f"expected 54×2×3 parts, got {np.shape(parts)}")
    if samples.max() > 1.0:
        samples = photo.srgb_to_linear(samples)
    return _classify_linear(samples, np.zeros(54) if spread is None else spread, settings, parts=parts)


def _unseen(samples: np.ndarray, spread: np.ndarray, settings: VisionSettings) -> dict[int, str]:
    """The stickers whose colour the photos do not show, with the reason: too dark (against the
    photo's own brightest sticker: exposure differs between photos) or not one colour (a finger or
    glare over most of it). The cube's other stickers decide their colour, or the reading names
    them as unsure. A sticker outside the picture, or a centre not seen (the centres name the
    classes), is an error at once."""
    photo_of = np.arange(54) // 9
    outside = [k for k in range(54) if np.isinf(spread[k])]
    if outside:
        raise UnreadableFaceletError(f"facelet{'s' if len(outside) > 1 else ''} {_names(outside)} "
                                     f"{'are' if len(outside) > 1 else 'is'} outside the picture: "
                                     "photograph the whole face", [facelet_name(k) for k in outside])
    peak = np.array([samples[photo_of == p].max() for p in range(6)])
    bright = samples.max(axis=1) / peak[photo_of]
    unseen = {k: "too dark: hidden or shadowed" for k in range(54) if bright[k] < settings.min_brightness}
    unseen.update({k: "not one colour: covered, or glare" for k in range(54)
                   if k not in unseen and spread[k] > settings.max_spread})
    centres = [k for k in CENTRE_FACELETS if k in unseen]
    if centres:
        raise UnreadableFaceletError(f"cannot read centre facelet{'s' if len(centres) > 1 else ''} "
                                     f"{_names(centres)}: {unseen[centres[0]]}", [facelet_name(k) for k in centres])
    return unseen


def _classify_linear(samples: np.ndarray, spread: np.ndarray, settings: VisionSettings,
                     grids: dict | None = None, turns: dict | None = None, parts: np.ndarray | None = None) -> Reading:
    unseen = _unseen(samples, spread, settings)
    model = _colour_model(samples, np.arange(54) // 9, settings, np.isin(np.arange(54), list(unseen)),
                          _visible_parts(parts, unseen))
    unseen.update({int(k): "unlike any of the six colours: covered?" for k in np.nonzero(model.unlike)[0]})
    for k in np.nonzero(model.partly)[0]:
        unseen[int(k)] = "partly covered: read from the part that is one colour"
    centres = list(CENTRE_FACELETS)
    d = model.distance
    cd = np.array([[d[centres[a], b] for b in range(6)] for a in range(6)]) + np.eye(6) * 99
    if cd.min() < 0.75:
        a, b = np.unravel_index(np.argmin(cd), cd.shape)
        names = [facelet_name(centres[a]), facelet_name(centres[b])]
        raise UnreadableFaceletError(f"centre stickers {names[0]} and {names[1]} look the same colour "
                                     "(is one photo of the wrong face?)", names)
    corners, edges, _total = _solve_pieces(model.costs)
    facelets = _facelets_of(corners, edges)
    assigned = np.array([FACES.index(ch) for ch in facelets])
    gap = _sticker_alternatives(model.costs, facelets)
    confidence = 1.0 / (1.0 + np.exp(-np.minimum(gap, 50)))
    confidence[centres] = 1.0
    own = d[np.arange(54), assigned]
    other = np.where(np.eye(6, dtype=bool)[assigned], np.inf, d).min(axis=1)
    margins = other / np.maximum(own, 1e-9)
    # Stickers that clearly look like another colour than the one the cube needs there: up to four
    # are the colour model's error that the cube corrects (white under warm light looks yellow);
    # more contradict the photos (a wrong lattice: nine stickers of something else), however valid the cube.
    nearest = d.argmin(axis=1)
    contradicted = [k for k in range(54) if d[k, nearest[k]] < settings.looks_within
                    and own[k] > settings.max_distance]
    if len(contradicted) >= settings.max_contradicted:
        detail = ", ".join(f"{facelet_name(k)} (looks {FACES[nearest[k]]}, the cube needs {FACES[assigned[k]]})"
                           for k in contradicted)
        raise UnreadableFaceletError(f"unsure of facelet{'s' if len(contradicted) > 1 else ''} {detail}",
                                     [facelet_name(k) for k in contradicted])
    unsure = [k for k in range(54) if confidence[k] < settings.min_confidence]
    if unsure:
        detail = ", ".join(f"{facelet_name(k)} ({FACES[assigned[k]]}, confidence {confidence[k]:.2f}"
                           f"{'; ' + unseen[k] if k in unseen else ''})" for k in unsure)
        raise UnreadableFaceletError(f"unsure of facelet{'s' if len(unsure) > 1 else ''} {detail}",
                                     [facelet_name(k) for k in unsure])
    Cube.from_facelets(facelets)
    srgb = photo.linear_to_srgb(model.balanced)
    return Reading(facelets, srgb, own, margins, confidence, grids or {}, turns or {},
                   tuple(sorted(facelet_name(k) for k in unseen if not model.partly[k])),
                   partly_seen=tuple(sorted(facelet_name(k) for k in np.nonzero(model.partly)[0])))


def _visible_parts(parts: np.ndarray | None, unseen: dict[int, str]) -> np.ndarray | None:
    """The stickers' point groups, without those of stickers too dark to see."""
    if parts is None:
        return None
    dark = [k for k, why in unseen.items() if why.startswith("too dark")]
    out = np.array(parts, float)
    out[dark] = np.nan
    return out


def read_faces(images: dict[str, np.ndarray], settings: VisionSettings = DEFAULT) -> Reading:
    """Read six face images (keys U R F D L B) into a validated facelet string.

    Raises FaceNotFoundError (no face in an image; `face` says which), ImageError (an image that is
    not a colour image), UnreadableFaceletError (a sticker it is unsure of, named) or
    InvalidCubeError (the stickers make no real cube)."""
    missing = [f for f in FACES if f not in images]
    if missing:
        raise ValueError(f"missing face image{'s' if len(missing) > 1 else ''} {', '.join(missing)}")
    found: dict[str, list[photo.FaceSamples]] = {}
    for f in FACES:
        try:
            image = checked_rgb(images[f])
            found[f] = photo.read_face_candidates(image, settings.finder)
        except ImageError as exc:
            err = ImageError(f"face {f}: {exc}")
            err.face = f
            raise err from None
        except photo.NoFaceFoundError as exc:
            raise FaceNotFoundError(f"face {f}: {exc}", f) from None
    return read_samples(found, settings)


def read_samples(found: dict, settings: VisionSettings = DEFAULT) -> Reading:
    """Orient and classify six faces' samples (see the module docstring).

    `found[face]` is one `photo.FaceSamples` or a list of them, best first (the lattices found in
    that photo). The best of each is read first; when that makes no confident, valid cube, each
    other lattice is tried in its photo's place (the faces whose stickers the error names first).
    The readings that succeed must agree: two different confident cubes are an error naming the
    faces, never a choice; the one given says, in a warning, which face was read from another
    lattice. If none succeeds, the first error stands."""
    options = {f: (v if isinstance(v, list) else [v]) for f, v in found.items()}
    first = {f: options[f][0] for f in FACES}
    try:
        return _read_oriented(first, settings)
    except InvalidCubeError as exc:
        error = exc
    named = {name[0] for name in getattr(error, "facelets", [])}
    readings: list[tuple[str, Reading]] = []
    for f in sorted(FACES, key=lambda face: face not in named):
        for alternative in options[f][1:]:
            try:
                readings.append((f, _read_oriented({**first, f: alternative}, settings)))
            except InvalidCubeError:
                continue
    if not readings:
        raise error
    cubes = {r.facelets for _f, r in readings}
    if len(cubes) > 1:
        faces = sorted({f for f, _r in readings}, key=FACES.index)
        raise UnreadableFaceletError(
            f"face{'s' if len(faces) > 1 else ''} {', '.join(faces)}: more than one grid of stickers in the "
            "picture makes a cube: take the photo with only the cube's face in view", [f"{f}5" for f in faces])
    face, reading = max(readings, key=lambda item: float(item[1].confidence.min()))
    note = (f"face {face} was read from another grid of stickers than the most face-like one in its picture "
            "(with that one the stickers made no cube): check it with --debug")
    return replace(reading, warnings=reading.warnings + (note,))


def _read_oriented(found: dict[str, "photo.FaceSamples"], settings: VisionSettings) -> Reading:
    raw = np.vstack([found[f].colours for f in FACES])
    raw_spread = np.concatenate([found[f].spread for f in FACES])
    raw_parts = _parts_of([found[f] for f in FACES])
    unseen = _unseen(raw, raw_spread, settings)
    model = _colour_model(raw, np.arange(54) // 9, settings, np.isin(np.arange(54), list(unseen)),
                          _visible_parts(raw_parts, unseen))
    labels = model.distance.argmin(axis=1).reshape(6, 9)
    labels[:, 4] = np.arange(6)
    deviations = np.array([found[f].deviations for f in FACES])
    cost, dev = _orientation_costs(np.where(np.isfinite(model.costs), model.costs, 1e6), deviations)
    score = cost + 1e-3 * dev  # equal fits: the orientation nearest each image's up
    flat = np.argsort(score, axis=None)
    best = tuple(int(q) for q in np.unravel_index(flat[0], score.shape))
    # Rivals within the margin are settled by the full joint reading (each piece used once, twist,
    # flip and parity), which the per-position score above leaves out.
    rivals: dict[bytes, tuple[float, float, tuple[int, ...], str]] = {}
    for index in flat[:64]:
        turns = tuple(int(q) for q in np.unravel_index(index, score.shape))
        if cost[turns] - cost[best] > settings.orientation_margin:
            break
        key = _oriented_labels(labels, turns).tobytes()
        if key in rivals:
            continue
        order = np.concatenate([9 * f + photo.rotation_order(q) for f, q in enumerate(turns)])
        corners, edges, total = _solve_pieces(model.costs[order])
        rivals[key] = (total, float(dev[turns]), turns, _facelets_of(corners, edges))
    lowest = min(total for total, _d, _t, _f in rivals.values())
    equal = sorted((d, t, f) for total, d, t, f in rivals.values() if total - lowest <= settings.orientation_margin)
    # Readings that fit as well (a cube near solved can be a real cube with faces turned): those the
    # stickers seen beyond the rims rule out go, with a warning; of the rest, the one nearest the
    # images' up, if every face where they differ is within `upright_within` of up, with a warning
    # (the photo may have been taken another way up); otherwise an error.
    ruled_out = (_ruled_out_by_rims(found, model, labels, [(t, f) for _d, t, f in equal], settings)
                 if len(equal) > 1 else set())
    if len(ruled_out) == len(equal):
        ruled_out = set()
    choice = next(t for i, (_d, t, _f) in enumerate(equal) if i not in ruled_out)
    read = _oriented_labels(labels, choice).reshape(6, 9)

    def faces_read_otherwise(other: tuple[int, ...]) -> list[int]:
        return [f for f in range(6) if not np.array_equal(_oriented_labels(labels, other).reshape(6, 9)[f], read[f])]

    warnings = []
    for i, (_d, other, _f) in enumerate(equal):
        if other == choice:
            continue
        faces = faces_read_otherwise(other)
        if i in ruled_out:
            for f in faces:
                turn = _TURN_NAMES[(other[f] - choice[f]) % 4]
                warnings.append(f"face {FACES[f]} turned by {turn} makes a valid cube too; the neighbouring faces' "
                                f"stickers seen beyond the rims rule that out: if in doubt, retake it with the "
                                f"face's top edge ({_TOP_OF[FACES[f]]}) at the top")
            continue
        doubtful = [FACES[f] for f in faces if deviations[f][choice[f]] > settings.upright_within]
        if doubtful:
            names = [f"{f}5" for f in doubtful]
            raise UnreadableFaceletError(
                f"face{'s' if len(doubtful) > 1 else ''} {', '.join(doubtful)} can be read turned by a "
                "quarter turn as well: take the photo with the face's top edge at the top of the picture",
                names)
        for f in faces:
            turn = _TURN_NAMES[(other[f] - choice[f]) % 4]
            warnings.append(f"face {FACES[f]} was read with its top at the top of its picture; turned by {turn} "
                            f"it makes a valid cube too: if the photo was taken another way up, retake it with "
                            f"the face's top edge ({_TOP_OF[FACES[f]]}) at the top")
    oriented = [found[f].oriented(choice[i]) for i, f in enumerate(FACES)]
    samples = np.vstack([o.colours for o in oriented])
    spread = np.concatenate([o.spread for o in oriented])
    turns = {f: choice[i] for i, f in enumerate(FACES)}
    try:
        reading = _classify_linear(samples, spread, settings, {f: found[f].grid for f in FACES}, turns,
                                   _parts_of(oriented))
        return replace(reading, warnings=tuple(dict.fromkeys(warnings)))
    except UnreadableFaceletError as exc:
        exc.turns = turns  # where the named stickers are in each image (for drawing them)
        raise


def _rim_neighbours() -> tuple[tuple[int, ...], ...]:
    """For each face, the 12 facelets of the neighbouring faces just across its rim, in the order of
    `photo.RIM_SIDES` read in facelet order: its top side left to right, its right side top to
    bottom, its bottom side right to left, its left side bottom to top."""
    partner = {}
    for pair in EDGE_FACELETS:
        partner[pair[0]], partner[pair[1]] = pair[1], pair[0]
    corner_of = {k: triple for triple in CORNER_FACELETS for k in triple}
    out = []
    for face in range(6):
        across = []
        for side in ((0, 1, 2), (2, 5, 8), (8, 7, 6), (6, 3, 0)):
            first, middle, last = (9 * face + i for i in side)
            neighbour = partner[middle] // 9
            across += [next(k for k in corner_of[first] if k // 9 == neighbour), partner[middle],
                       next(k for k in corner_of[last] if k // 9 == neighbour)]
        out.append(tuple(across))
    return tuple(out)


RIM_NEIGHBOURS = _rim_neighbours()


def _ruled_out_by_rims(found: dict[str, "photo.FaceSamples"], model: _ColourModel, labels: np.ndarray,
                       candidates: list[tuple[tuple[int, ...], str]], settings: VisionSettings) -> set[int]:
    """Which of several equally fitting readings (face turns, facelets) the stickers seen beyond the
    faces' rims rule out: those that another reading beats in every way their rims can lie
    (`_rim_votes`: some votes for the other, none against). A face photographed at an angle shows
    the first rows of the faces next to it, and each reading says which colours those are; a face
    that looks the same turned (a half turn of a face in two-colour stripes) is one reading with
    several ways its rim can lie. Measured (`benchmarks/inspect_photos.py`, four sets of 100
    cubes): such votes picked a face's true turn over a wrong one 2,282 times and a wrong one 76
    times, so a reading that rests on them is given with a warning, never silently."""
    rims = _rims_seen(found, model)
    if not rims:
        return set()
    variants = [_rim_variants(labels, turns, rims) for turns, _f in candidates]
    if sum(len(v) for v in variants) > 16:      # many equal readings (a cube near solved): left to the pictures
        return set()

    def beats(a: tuple[tuple[int, ...], str], b: tuple[tuple[int, ...], str]) -> bool:
        wins, losses = _rim_votes(rims, a, b, settings)
        return wins > 0 and losses == 0

    return {i for i, (_t, facelets) in enumerate(candidates)
            if all(any(beats((other, other_facelets), (turns, facelets))
                       for j, (_o, other_facelets) in enumerate(candidates) if j != i for other in variants[j])
                   for turns in variants[i])}


def _rim_variants(labels: np.ndarray, turns: tuple[int, ...], rims: dict) -> list[tuple[int, ...]]:
    """The face turns that read every face with rim samples as `turns` does (a face that looks the
    same turned has several)."""
    options = []
    for i, f in enumerate(FACES):
        same = [q for q in range(4) if f in rims and
                np.array_equal(labels[i][photo.rotation_order(q)], labels[i][photo.rotation_order(turns[i])])]
        options.append(same or [turns[i]])
    return [tuple(t) for t in itertools.product(*options)]


def _rims_seen(found: dict[str, "photo.FaceSamples"], model: _ColourModel) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per face with rim samples: which of its 12 grid rim positions show a sticker, and their
    distances (12×6) from each class."""
    return {f: (np.isfinite(found[f].rim).all(axis=1), model.distance_of(np.nan_to_num(found[f].rim), FACES.index(f)))
            for f in FACES if found[f].rim is not None}


def _rim_votes(rims: dict[str, tuple[np.ndarray, np.ndarray]], a: tuple[tuple[int, ...], str],
               b: tuple[tuple[int, ...], str], settings: VisionSettings) -> tuple[int, int]:
    """(votes for reading a, votes for reading b): rim stickers where the two readings put different
    colours, and one looks like a's colour (within `looks_within` spreads) and clearly unlike b's
    (beyond `max_distance`), or the other way round. A reading is (face turns, facelets)."""
    def predicted(reading, f: str, g: int) -> int:
        turns, facelets = reading
        i = FACES.index(f)
        return FACES.index(facelets[RIM_NEIGHBOURS[i][(g - 3 * turns[i]) % 12]])

    wins = losses = 0
    for f, (seen, distance) in rims.items():
        for g in np.nonzero(seen)[0]:
            ca, cb = predicted(a, f, g), predicted(b, f, g)
            if ca != cb:
                da, db = distance[g, ca], distance[g, cb]
                wins += bool(da <= settings.looks_within and db > settings.max_distance)
                losses += bool(db <= settings.looks_within and da > settings.max_distance)
    return wins, losses


def rim_votes(found: dict[str, "photo.FaceSamples"], reading: Reading,
              settings: VisionSettings = DEFAULT) -> list[tuple[str, int, int, int]]:
    """For a reading and the samples it came from (`found[face]` the one it used), the rim votes
    for each face's turn against each of its three other turns: (face, other turn, votes for the
    reading's turn, votes for the other). What `_ruled_out_by_rims` relies on, for measuring it."""
    oriented = [found[f].oriented(reading.turns[f]) for f in FACES]
    model = _colour_model(np.vstack([o.colours for o in oriented]), np.arange(54) // 9, settings)
    turns = tuple(reading.turns[f] for f in FACES)
    rims = _rims_seen(found, model)
    out = []
    for i, f in enumerate(FACES):
        if f not in rims:
            continue
        for other in range(4):
            if other != turns[i]:
                wrong = turns[:i] + (other,) + turns[i + 1:]
                votes = _rim_votes({f: rims[f]}, (turns, reading.facelets), (wrong, reading.facelets), settings)
                out.append((f, other, *votes))
    return out


def _parts_of(faces: list["photo.FaceSamples"]) -> np.ndarray | None:
    """The six faces' point groups as 54×2×3, or None when a face has none (rectified crops)."""
    if any(f.parts is None for f in faces):
        return None
    return np.concatenate([f.parts for f in faces])


_TURN_NAMES = {1: "a quarter turn clockwise", 2: "a half turn", 3: "a quarter turn anticlockwise"}

_TOP_OF = {"U": "B", "D": "F", "R": "U", "F": "U", "L": "U", "B": "U"}
"""The neighbouring face at the top of each face in facelet order."""


def _oriented_labels(labels: np.ndarray, turns) -> np.ndarray:
    return np.concatenate([labels[f][photo.rotation_order(q)] for f, q in enumerate(turns)])


# ------------------------------------------------------------------------------------------------
# Image files


MAX_IMAGE_BYTES = 256 * 1024 * 1024
"""Largest image file read (a 40-megapixel PNG is well under this; /dev/zero is refused at once)."""

MAX_PIXELS = 40_000_000
"""Largest image read (a face photo needs far fewer; a bigger header is damage or a decompression bomb)."""


def checked_rgb(image) -> np.ndarray:
    """The image as a contiguous H×W×3 uint8 array; ImageError if it is no colour image of 9×9 or more."""
    a = np.asarray(image)
    if a.ndim != 3 or a.shape[2] not in (3, 4):
        raise ImageError(f"expected an H×W×3 colour image, got shape {a.shape}")
    if a.shape[0] < 9 or a.shape[1] < 9:
        raise ImageError(f"image of {a.shape[1]}×{a.shape[0]} pixels is too small to show 3×3 stickers")
    return np.ascontiguousarray(a[:, :, :3]).astype(np.uint8)


def save_png(path, image) -> None:
    """Write an H×W×3 (or ×4, or H×W grey) uint8 array as a PNG file, atomically."""
    from PIL import Image

    from rubikbot.files import atomic_path

    a = np.ascontiguousarray(np.asarray(image, dtype=np.uint8))
    with atomic_path(path) as tmp:
        Image.fromarray(a).save(tmp, format="PNG")


def load_image(path) -> np.ndarray:
    """An H×W×3 uint8 array from an image file Pillow reads (EXIF orientation applied) or a .npy
    array. ImageError with the file name and the reason for anything else."""
    import io
    import warnings

    from PIL import Image, ImageOps, UnidentifiedImageError

    from rubikbot.files import UnreadableFile, read_bytes

    path = Path(path)
    try:
        data = read_bytes(path, MAX_IMAGE_BYTES)
    except UnreadableFile as exc:
        raise ImageError(f"{path}: cannot read ({exc})") from None
    too_large = (f"{path}: %d×%d pixels is too large for a face image "
                 f"(at most {MAX_PIXELS // 1_000_000} megapixels)")
    if data.startswith(b"\x93NUMPY"):
        return _load_npy(data, path, too_large)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(data)) as im:
                w, h = im.size  # from the header: nothing decoded yet
                if w * h > MAX_PIXELS:
                    raise ImageError(too_large % (w, h))
                if im.getexif().get(0x0112, 1) != 1:
                    im = ImageOps.exif_transpose(im)
                return np.asarray(im if im.mode == "RGB" else im.convert("RGB"))
    except ImageError:
        raise
    except UnidentifiedImageError:
        raise ImageError(f"{path}: not an image file (JPEG, PNG, WebP, TIFF, BMP, PPM …) or .npy array") from None
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as exc:
        raise ImageError(f"{path}: refused as a decompression bomb ({exc})") from None
    except (OSError, ValueError, SyntaxError, EOFError) as exc:
        raise ImageError(f"{path}: damaged or truncated image ({exc})") from None


def _load_npy(data: bytes, path: Path, too_large: str) -> np.ndarray:
    """A .npy image from its bytes: the header's shape is checked against the pixel limit and the
    file's length before any array is made."""
    import io

    from numpy.lib import format as npy

    fh = io.BytesIO(data)
    try:
        version = npy.read_magic(fh)
        shape, _fortran, dtype = (npy.read_array_header_1_0(fh) if version == (1, 0)
                                  else npy.read_array_header_2_0(fh))
    except (ValueError, OSError, SyntaxError) as exc:
        raise ImageError(f"{path}: corrupt .npy array ({exc})") from None
    if len(shape) != 3 or shape[2] not in (3, 4):
        raise ImageError(f"{path}: expected an H×W×3 colour image, got shape {shape}")
    if shape[0] * shape[1] > MAX_PIXELS:
        raise ImageError(too_large % (shape[1], shape[0]))
    if dtype.hasobject or len(data) - fh.tell() < shape[0] * shape[1] * shape[2] * dtype.itemsize:
        raise ImageError(f"{path}: corrupt .npy array (the header claims more than the file holds)")
    arr = np.load(io.BytesIO(data), allow_pickle=False)
    return np.asarray(arr)[:, :, :3].astype(np.uint8)


def read_rectified_faces(images: dict[str, np.ndarray], settings: VisionSettings = DEFAULT) -> Reading:
    """`read_faces` for images that are already the faces, rectified and upright (a simulator that
    knows where the cube is, `rubikbot.backends.pybullet.camera.Camera.face_view`): the 3×3 lattice
    fills the image, so it is not searched for; the colours are classified as for photos."""
    missing = [f for f in FACES if f not in images]
    if missing:
        raise ValueError(f"missing face image{'s' if len(missing) > 1 else ''} {', '.join(missing)}")
    found = {}
    for f in FACES:
        try:
            image = checked_rgb(images[f])
        except ImageError as exc:
            err = ImageError(f"face {f}: {exc}")
            err.face = f
            raise err from None
        h, w = image.shape[:2]
        lattice = np.array([[w / 3, 0, w / 2], [0, h / 3, h / 2], [0, 0, 1]], float)
        grid = photo.Grid(lattice, tuple((a, b) for b in (-1, 0, 1) for a in (-1, 0, 1)))
        found[f] = photo.sample_grid(image, grid, settings.finder)
    return read_samples(found, settings)

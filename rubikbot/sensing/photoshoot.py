"""Synthetic photos of a cube's faces, as a person with a phone would take them.

`photograph(cube, face, rng, conditions)` renders one face of a 3D cube model through a pinhole
camera: the whole cube body with rounded stickers (the neighbouring faces show when it is seen at
an angle), a cluttered scene behind it, fingers holding it, a light with shading, soft shadows,
glare on glossy stickers, a colour cast from the room's light that the camera's white balance only
partly removes, exposure, sensor noise, blur and JPEG compression. `Conditions.random(rng)` draws
every one of these at random within the ranges of docs/inspect.md; `Conditions.clean()` is a head-on,
evenly lit view on a plain background.

This module knows nothing about how the reader works: it draws scenes, it does not look for stickers.
The benchmark (benchmarks/inspect_photos.py) and `rubikbot render` use it.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, replace

import numpy as np
from PIL import Image, ImageDraw, ImageFilter

from rubikbot.cube import FACES, Cube
from rubikbot.sensing.photo import linear_to_srgb, srgb_to_linear

# Sticker colour schemes (sRGB albedo) of cube brands, keyed by colour name. The standard colour
# placement: U white, R red, F green, D yellow, L orange, B blue.
SCHEMES: dict[str, dict[str, tuple[int, int, int]]] = {
    "classic": {"white": (236, 236, 230), "red": (183, 18, 52), "green": (0, 155, 72),
                "yellow": (255, 213, 0), "orange": (255, 88, 0), "blue": (0, 70, 173)},
    "speedcube": {"white": (248, 248, 248), "red": (226, 34, 34), "green": (48, 200, 60),
                  "yellow": (250, 236, 30), "orange": (255, 146, 10), "blue": (24, 112, 232)},
    "budget": {"white": (225, 228, 222), "red": (200, 20, 20), "green": (10, 170, 30),
               "yellow": (235, 235, 20), "orange": (250, 120, 40), "blue": (20, 30, 190)},
}
COLOUR_OF_FACE = {"U": "white", "R": "red", "F": "green", "D": "yellow", "L": "orange", "B": "blue"}

# Face frames in cube coordinates (x right, y up, z towards the viewer of F): the outward normal and
# the face's reading "up"; right = up × normal. Facelet (row, col) of a face sits at
# 1.5·normal + (col − 1)·right + (1 − row)·up, in units of one cubie.
NORMALS = {"U": (0, 1, 0), "R": (1, 0, 0), "F": (0, 0, 1), "D": (0, -1, 0), "L": (-1, 0, 0), "B": (0, 0, -1)}
UPS = {"U": (0, 0, -1), "R": (0, 1, 0), "F": (0, 1, 0), "D": (0, 0, 1), "L": (0, 1, 0), "B": (0, 1, 0)}


def face_frame(face: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n, u = np.array(NORMALS[face], float), np.array(UPS[face], float)
    return n, u, np.cross(u, n)


@dataclass(frozen=True)
class Conditions:
    """Everything that varies between photos (angles in degrees, fractions of the frame)."""

    width: int = 800
    height: int = 600
    tilt: float = 0.0            # angle between the camera's axis and the face normal
    tilt_azimuth: float = 0.0    # direction of the tilt
    roll: float = 0.0            # in-plane rotation of the camera about its axis
    fov: float = 60.0            # horizontal field of view
    fill: float = 0.5            # face size as a fraction of the frame's shorter side
    offset: tuple[float, float] = (0.0, 0.0)  # face centre from the frame centre, fractions of the free room
    scheme: str = "classic"
    sticker_size: float = 0.9    # sticker side as a fraction of the cubie
    corner_radius: float = 0.12  # sticker corner rounding as a fraction of its side
    body: tuple[int, int, int] = (22, 22, 24)
    background: str = "plain"    # "plain" or "clutter"
    plain_colour: tuple[int, int, int] = (200, 200, 205)
    fingers: int = 0
    light: tuple[float, float, float] = (0.3, 0.5, 1.0)  # direction towards the light, camera frame
    ambient: float = 0.6
    kelvin: float = 6500.0       # colour temperature of the room light
    white_balance: float = 1.0   # how much of the cast the camera removes (1 = all)
    exposure: float = 1.0
    shadows: int = 0
    glare: int = 0               # glossy highlights
    noise: float = 0.0           # sensor noise, standard deviation in 0..1 linear units
    blur: float = 0.0            # Gaussian blur radius in pixels
    jpeg_quality: int | None = None
    exif_rotation: int = 0       # 0, 90, 180 or 270: stored rotated, with the EXIF tag that undoes it

    @staticmethod
    def clean(width: int = 480, height: int = 480) -> "Conditions":
        """A head-on, evenly lit, noise-free view on a plain background (face fills 70 %)."""
        return Conditions(width=width, height=height, fill=0.7, ambient=0.85, light=(0.0, 0.0, 1.0))

    @staticmethod
    def random(rng: np.random.Generator) -> "Conditions":
        """Phone photos as people take them: every condition drawn within the documented ranges."""
        w, h = [(640, 480), (800, 600), (1024, 768), (1280, 960), (1200, 1600), (960, 720)][rng.integers(6)]
        return Conditions(
            width=int(w), height=int(h), tilt=float(35 * math.sqrt(rng.uniform())),
            tilt_azimuth=float(rng.uniform(0, 360)), roll=float(rng.uniform(0, 360)),
            fov=float(rng.uniform(40, 70)), fill=float(rng.uniform(0.15, 0.9)),
            offset=(float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1))),
            scheme=str(rng.choice(sorted(SCHEMES))), sticker_size=float(rng.uniform(0.84, 0.94)),
            corner_radius=float(rng.uniform(0.02, 0.25)),
            body=tuple(int(v) for v in rng.integers(8, 45) + rng.integers(-4, 5, 3).clip(0)),
            background="clutter" if rng.uniform() < 0.85 else "plain",
            plain_colour=tuple(int(v) for v in rng.integers(40, 250, 3)),
            fingers=int(rng.integers(0, 5)),
            light=tuple(float(v) for v in (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.4, 1.5))),
            ambient=float(rng.uniform(0.35, 0.8)), kelvin=float(rng.uniform(2700, 6500)),
            white_balance=float(rng.uniform(0.0, 1.0)), exposure=float(2 ** rng.uniform(-0.8, 0.6)),
            shadows=int(rng.integers(0, 3)), glare=int(rng.choice(4, p=[0.4, 0.35, 0.15, 0.1])),
            noise=float(rng.uniform(0.0, 0.03)), blur=float(rng.uniform(0.0, 1.4)),
            jpeg_quality=int(rng.integers(60, 96)),
            exif_rotation=int(rng.choice([0, 0, 0, 90, 180, 270])))


def kelvin_rgb(kelvin: float) -> np.ndarray:
    """Linear RGB of a black body at `kelvin`, scaled so that its largest channel is 1 (Planck's law
    integrated against the sRGB primaries' rough spectral bands)."""
    wavelengths = np.linspace(380e-9, 780e-9, 81)
    c1, c2 = 3.7418e-16, 1.4388e-2
    spectrum = c1 / wavelengths ** 5 / (np.exp(c2 / (wavelengths * kelvin)) - 1)
    nm = wavelengths * 1e9
    bands = np.stack([np.exp(-0.5 * ((nm - 600) / 40) ** 2), np.exp(-0.5 * ((nm - 545) / 35) ** 2),
                      np.exp(-0.5 * ((nm - 450) / 30) ** 2)])
    rgb = bands @ spectrum
    ref = bands @ (c1 / wavelengths ** 5 / (np.exp(c2 / (wavelengths * 6500.0)) - 1))
    rgb = rgb / ref
    return rgb / rgb.max()


_to_linear = srgb_to_linear


def _to_srgb(linear: np.ndarray) -> np.ndarray:
    return (linear_to_srgb(linear) + 0.5).astype(np.uint8)


class _Camera:
    def __init__(self, eye: np.ndarray, forward: np.ndarray, up: np.ndarray, focal: float,
                 centre: tuple[float, float]) -> None:
        self.eye = eye
        self.forward = forward / np.linalg.norm(forward)
        right = np.cross(self.forward, up)
        self.right = right / np.linalg.norm(right)
        self.up = np.cross(self.right, self.forward)
        self.focal, self.centre = focal, centre

    def project(self, points: np.ndarray) -> np.ndarray:
        d = np.atleast_2d(points) - self.eye
        z = d @ self.forward
        return np.stack([self.centre[0] + self.focal * (d @ self.right) / z,
                         self.centre[1] - self.focal * (d @ self.up) / z], axis=1)

    def depth(self, point: np.ndarray) -> float:
        return float((point - self.eye) @ self.forward)


def _rotate(v: np.ndarray, axis: np.ndarray, degrees: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    a = math.radians(degrees)
    return v * math.cos(a) + np.cross(axis, v) * math.sin(a) + axis * (axis @ v) * (1 - math.cos(a))


def _rounded_square(centre, right, up, half: float, radius: float, steps: int = 4) -> np.ndarray:
    """Corner points (3D) of a square with rounded corners in the plane spanned by right and up."""
    pts = []
    inner = half - radius
    for k, (sx, sy) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):
        start = 90 * k
        for i in range(steps + 1):
            a = math.radians(start + 90 * i / steps)
            x = sx * inner + radius * math.cos(a)
            y = sy * inner + radius * math.sin(a)
            pts.append(centre + x * right + y * up)
    return np.array(pts)


def _clutter(draw: ImageDraw.ImageDraw, rng: np.random.Generator, size: tuple[int, int]) -> None:
    """A room behind the cube: a table edge, objects, papers, text-like strokes, tiles."""
    w, h = size
    horizon = rng.uniform(0.2, 0.8) * h
    draw.rectangle([0, 0, w, h], fill=tuple(int(v) for v in rng.integers(60, 230, 3)))
    draw.polygon([(0, horizon + rng.uniform(-0.2, 0.2) * h), (w, horizon + rng.uniform(-0.2, 0.2) * h),
                  (w, h), (0, h)], fill=tuple(int(v) for v in rng.integers(30, 200, 3)))
    if rng.uniform() < 0.3:  # a tiled wall or a checked cloth
        step = rng.uniform(0.03, 0.09) * w
        c1, c2 = (tuple(int(v) for v in rng.integers(0, 255, 3)) for _ in range(2))
        y0 = rng.uniform(0, 0.5) * h
        for i in range(int(w / step) + 1):
            for j in range(int(0.4 * h / step) + 1):
                draw.rectangle([i * step, y0 + j * step, (i + 1) * step - 2, y0 + (j + 1) * step - 2],
                               fill=c1 if (i + j) % 2 else c2)
    for _ in range(int(rng.integers(6, 25))):
        colour = tuple(int(v) for v in rng.integers(0, 256, 3))
        x, y = rng.uniform(-0.1, 1.1) * w, rng.uniform(-0.1, 1.1) * h
        s = rng.uniform(0.02, 0.3) * min(w, h)
        kind = rng.integers(5)
        if kind == 0:
            draw.ellipse([x - s, y - s * rng.uniform(0.3, 1), x + s, y + s], fill=colour)
        elif kind == 1:
            angle = rng.uniform(0, math.pi)
            corners = [(x + s * math.cos(angle + a) * rng.uniform(0.5, 1.5),
                        y + s * math.sin(angle + a) * rng.uniform(0.5, 1.5)) for a in (0, 1.6, 3.1, 4.7)]
            draw.polygon(corners, fill=colour)
        elif kind == 2:
            draw.line([(x, y), (x + rng.uniform(-3, 3) * s, y + rng.uniform(-3, 3) * s)], fill=colour,
                      width=int(rng.integers(1, 12)))
        elif kind == 3:  # text-like strokes on a paper
            draw.rectangle([x, y, x + 2 * s, y + 1.4 * s], fill=(235, 235, 228))
            for line in range(int(rng.integers(3, 9))):
                yy = y + 0.15 * s + line * 0.15 * s
                draw.line([(x + 0.1 * s, yy), (x + rng.uniform(0.5, 1.9) * s, yy)], fill=(30, 30, 40),
                          width=max(1, int(0.04 * s)))
        else:  # a small coloured square (a sticky note, a die, a button)
            q = s * 0.3
            draw.rectangle([x - q, y - q, x + q, y + q], fill=colour)


def _finger_polygons(rng, quad: np.ndarray, count: int) -> list[tuple[np.ndarray, float]]:
    """Fingers (capsules as point lists, width) that reach the face outline from outside."""
    centre = quad.mean(axis=0)
    fingers = []
    for _ in range(count):
        edge = int(rng.integers(4))
        a, b = quad[edge], quad[(edge + 1) % 4]
        t = rng.uniform(0.1, 0.9)
        touch = a + t * (b - a)
        outward = touch - centre
        outward /= np.linalg.norm(outward) + 1e-9
        side = np.linalg.norm(b - a)
        width = side * rng.uniform(0.12, 0.22)
        tip = touch - outward * side * rng.uniform(-0.05, 0.06)  # up to just over the outer stickers' rims
        base = touch + outward * side * rng.uniform(0.8, 2.5) + (b - a) * rng.uniform(-0.3, 0.3)
        fingers.append((np.array([tip, base]), width))
    return fingers


def photograph(cube: Cube, face: str, rng: np.random.Generator, conditions: Conditions) -> Image.Image:
    """A photo of `face` of `cube` under `conditions` (a Pillow image; `encode` makes the file)."""
    c = conditions
    scale = 2  # supersampling for smooth edges
    W, H = c.width * scale, c.height * scale
    n, u, r = face_frame(face)
    # Camera: from the face's normal tilted by `tilt`, rolled by `roll` about its axis.
    tilt_axis = _rotate(r, n, c.tilt_azimuth)
    view = _rotate(n, tilt_axis, c.tilt)
    cam_up = _rotate(u, view, -c.roll)
    focal = W / (2 * math.tan(math.radians(c.fov) / 2))
    corners3 = [1.5 * n + 1.5 * (sx * r + sy * u) for sx, sy in ((-1, 1), (1, 1), (1, -1), (-1, -1))]
    fill = c.fill
    for _attempt in range(20):  # a person frames the whole face: step back until it fits
        distance = focal * 3.0 / (fill * min(W, H)) + 1.5
        eye = 1.5 * n + view * (distance - 1.5)
        probe = _Camera(eye, -view, cam_up, focal, (0.0, 0.0))
        quad = probe.project(np.array(corners3))
        lo, hi = quad.min(axis=0), quad.max(axis=0)
        if ((hi - lo) <= 0.9 * np.array([W, H])).all():
            break
        fill *= 0.93
    room = np.array([W, H]) - (hi - lo)
    room = np.maximum(room, 0) * 0.4
    centre = (W / 2 - (lo + hi)[0] / 2 + c.offset[0] * room[0], H / 2 - (lo + hi)[1] / 2 + c.offset[1] * room[1])
    cam = _Camera(eye, -view, cam_up, focal, centre)

    canvas = Image.new("RGB", (W, H), c.plain_colour)
    draw = ImageDraw.Draw(canvas)
    if c.background == "clutter":
        _clutter(draw, rng, (W, H))
    scheme = SCHEMES[c.scheme]
    light = np.array(c.light, float)
    light /= np.linalg.norm(light)
    light_world = light[0] * cam.right + light[1] * cam.up - light[2] * cam.forward
    facelets = cube.facelets
    body = np.array(c.body, float)
    visible = []
    for f in FACES:
        fn, fu, fr = face_frame(f)
        if (eye - 1.5 * fn) @ fn <= 0:
            continue
        visible.append((cam.depth(1.5 * fn), f, fn, fu, fr))
    for _depth, f, fn, fu, fr in sorted(visible, reverse=True):
        shade = c.ambient + (1 - c.ambient) * max(0.0, float(fn @ light_world))
        outline = cam.project(np.array([1.5 * fn + 1.5 * (sx * fr + sy * fu)
                                        for sx, sy in ((-1, 1), (1, 1), (1, -1), (-1, -1))]))
        draw.polygon([tuple(p) for p in outline], fill=tuple(int(v) for v in np.clip(body * shade, 0, 255)))
        for k in range(9):
            row, col = divmod(k, 3)
            name = COLOUR_OF_FACE[facelets[9 * FACES.index(f) + k]]
            albedo = _to_linear(np.array(scheme[name])) * rng.uniform(0.96, 1.03)
            colour = _to_srgb(albedo * shade)
            centre3 = 1.5 * fn + (col - 1) * fr + (1 - row) * fu
            half = c.sticker_size / 2
            pts = cam.project(_rounded_square(centre3, fr, fu, half, c.corner_radius * c.sticker_size))
            draw.polygon([tuple(p) for p in pts], fill=tuple(int(v) for v in colour))
    skin = np.array([rng.uniform(150, 240), rng.uniform(100, 190), rng.uniform(80, 160)])
    for points, width in _finger_polygons(rng, cam.project(np.array(corners3)), c.fingers):
        tone = tuple(int(v) for v in np.clip(skin * rng.uniform(0.85, 1.1), 0, 255))
        draw.line([tuple(p) for p in points], fill=tone, width=int(width))
        for p in points:
            draw.ellipse([p[0] - width / 2, p[1] - width / 2, p[0] + width / 2, p[1] + width / 2], fill=tone)
    image = canvas.resize((c.width, c.height), Image.Resampling.BOX)

    linear = _to_linear(np.asarray(image))
    h, w = c.height, c.width
    yy, xx = np.mgrid[0:h, 0:w] / max(h, w)
    gradient = 1.0 + rng.uniform(-0.25, 0.25) * (xx - 0.5) + rng.uniform(-0.25, 0.25) * (yy - 0.5)
    vignette = 1.0 - rng.uniform(0.0, 0.35) * ((xx - 0.5 * w / max(h, w)) ** 2 + (yy - 0.5 * h / max(h, w)) ** 2)
    field = gradient * vignette
    if c.shadows:
        mask = Image.new("L", (w, h), 0)
        md = ImageDraw.Draw(mask)
        for _ in range(c.shadows):
            x, y = rng.uniform(0, w), rng.uniform(0, h)
            s = rng.uniform(0.2, 0.7) * min(w, h)
            md.polygon([(x + s * math.cos(a) * rng.uniform(0.4, 1.4), y + s * math.sin(a) * rng.uniform(0.4, 1.4))
                        for a in np.linspace(0, 2 * math.pi, 7)[:-1]], fill=int(rng.integers(60, 150)))
        soft = np.asarray(mask.filter(ImageFilter.GaussianBlur(rng.uniform(0.01, 0.05) * min(w, h))), float)
        field = field * (1.0 - soft / 255.0)
    linear = linear * field[:, :, None]
    cast = kelvin_rgb(c.kelvin) ** (1.0 - c.white_balance)
    linear = linear * (cast / cast.max() * c.exposure)[None, None, :]
    quad_px = cam.project(np.array(corners3)) / scale
    if c.glare:
        spots = np.zeros((h, w))
        side = np.linalg.norm(quad_px[1] - quad_px[0])
        for _ in range(c.glare):
            a, b = rng.uniform(0.05, 0.95, 2)
            p = quad_px[0] + a * (quad_px[1] - quad_px[0]) + b * (quad_px[3] - quad_px[0])
            sx, sy = side * rng.uniform(0.02, 0.10), side * rng.uniform(0.015, 0.06)
            angle = rng.uniform(0, math.pi)
            dx, dy = xx * max(h, w) - p[0], yy * max(h, w) - p[1]
            ex = (dx * math.cos(angle) + dy * math.sin(angle)) / sx
            ey = (-dx * math.sin(angle) + dy * math.cos(angle)) / sy
            spots += rng.uniform(0.4, 1.2) * np.exp(-0.5 * (ex ** 2 + ey ** 2))
        linear = linear + spots[:, :, None] * c.exposure
    if c.noise:
        linear = linear + rng.normal(0.0, c.noise, linear.shape) * np.sqrt(np.clip(linear, 0.01, 1.0))
    image = Image.fromarray(_to_srgb(linear))
    if c.blur:
        image = image.filter(ImageFilter.GaussianBlur(c.blur))
    return image


def encode(image: Image.Image, conditions: Conditions, fmt: str | None = None) -> bytes:
    """The photo as a file's bytes: JPEG at the conditions' quality (PNG when it has none, or when
    `fmt` is "png"), stored turned by `exif_rotation` with the EXIF Orientation tag that undoes it."""
    fmt = fmt or ("jpeg" if conditions.jpeg_quality else "png")
    stored, orientation = image, 1
    if conditions.exif_rotation:
        # Orientation 6: the stored pixels must be turned 90° clockwise to show; 3: 180°; 8: 270°.
        orientation = {90: 6, 180: 3, 270: 8}[conditions.exif_rotation]
        stored = image.rotate({90: 90, 180: 180, 270: 270}[conditions.exif_rotation], expand=True)
    exif = Image.Exif()
    exif[0x0112] = orientation
    out = io.BytesIO()
    if fmt == "png":
        stored.save(out, format="PNG", exif=exif)
    else:
        stored.save(out, format="JPEG", quality=conditions.jpeg_quality or 90, exif=exif)
    return out.getvalue()


def photo_set(cube: Cube, rng: np.random.Generator, base: Conditions | None = None,
              jitter: bool = True) -> dict[str, tuple[Image.Image, Conditions]]:
    """Six photos of one cube taken in one room: one light and one camera, with the per-photo changes
    a phone makes (framing, angle, exposure and white balance drift). `base=None` draws the room."""
    room = base or Conditions.random(rng)
    out = {}
    for f in FACES:
        c = Conditions.random(rng) if jitter else room
        c = replace(c, scheme=room.scheme, body=room.body, sticker_size=room.sticker_size,
                    corner_radius=room.corner_radius, kelvin=float(np.clip(room.kelvin + rng.normal(0, 150), 2700, 6500)),
                    white_balance=float(np.clip(room.white_balance + rng.normal(0, 0.1), 0, 1)),
                    width=room.width, height=room.height) if jitter else c
        out[f] = (photograph(cube, f, rng, c), c)
    return out

"""`rubikbot inspect` on photos: image files through Pillow, the lattice finder, the joint reading,
`--json` / `--debug`, bad input, and `rubikbot render`."""

from __future__ import annotations

import io
import json
import struct
import time
import zlib
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from rubikbot.cli import main
from rubikbot.cube import FACES, Cube
from rubikbot.sensing import photo, photoshoot, vision


def write_set(folder, cube, rng, conditions=None, fmt=None):
    """Six photos of `cube` as folder/<face>.<ext>; FACE=FILE arguments."""
    shots = (photoshoot.photo_set(cube, rng) if conditions is None else
             {f: (photoshoot.photograph(cube, f, rng, conditions), conditions) for f in FACES})
    args = []
    for f, (image, c) in shots.items():
        ext = "png" if (fmt or ("jpeg" if c.jpeg_quality else "png")) == "png" else "jpg"
        path = folder / f"{f}.{ext}"
        path.write_bytes(photoshoot.encode(image, c, fmt))
        args.append(f"{f}={path}")
    return args


HARD = replace(photoshoot.Conditions(), width=800, height=600, tilt=30, tilt_azimuth=40, roll=200, fov=60,
               fill=0.35, offset=(0.5, -0.3), background="clutter", fingers=3, kelvin=3300,
               white_balance=0.6, exposure=0.8, shadows=1, glare=1, noise=0.02, blur=0.8,
               jpeg_quality=65, exif_rotation=90, scheme="speedcube")


@pytest.mark.parametrize("seed", [11, 12])
def test_reads_phone_photos(tmp_path, seed):
    """Random photo sets (clutter, angles, casts, glare, JPEG, EXIF) read exactly through the CLI."""
    rng = np.random.default_rng(seed)
    cube = Cube.random(seed)
    args = write_set(tmp_path, cube, rng)
    res = CliRunner().invoke(main, ["inspect", "--json", *args])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["facelets"] == cube.facelets
    assert set(doc["confidence"]) == {vision.facelet_name(k) for k in range(54)}
    assert doc["min_confidence"] >= vision.DEFAULT.min_confidence


def test_reads_one_hard_condition_set(tmp_path):
    """One fixed hard setting for every face: 30° off head on, rotated 200°, a warm cast the white
    balance left (3300 K, 60 % corrected), fingers, shadow, glare, noise, blur, JPEG 65, stored turned with an EXIF tag."""
    rng = np.random.default_rng(3)
    cube = Cube.random(3)
    args = write_set(tmp_path, cube, rng, HARD)
    res = CliRunner().invoke(main, ["inspect", *args])
    assert res.exit_code == 0, res.output
    assert cube.facelets in res.output


def test_exif_orientation_is_applied(tmp_path):
    rng = np.random.default_rng(0)
    image = photoshoot.photograph(Cube.random(0), "F", rng, photoshoot.Conditions.clean(120, 80))
    for turn in (0, 90, 180, 270):
        path = tmp_path / f"r{turn}.png"
        path.write_bytes(photoshoot.encode(image, replace(photoshoot.Conditions(), exif_rotation=turn), "png"))
        stored = Image.open(path)
        assert stored.size == ((80, 120) if turn in (90, 270) else (120, 80))
        assert np.array_equal(vision.load_image(path), np.asarray(image))


@pytest.mark.parametrize("fmt, mode, options", [
    ("PNG", "P", {}), ("PNG", "I;16", {}), ("PNG", "LA", {}), ("PNG", "RGBA", {"interlace": 1}),
    ("JPEG", "RGB", {"quality": 70}), ("JPEG", "L", {}), ("WEBP", "RGB", {}), ("TIFF", "RGB", {}),
    ("BMP", "RGB", {}), ("PPM", "RGB", {}),
])
def test_every_kind_of_image_file(tmp_path, fmt, mode, options):
    rgb = Image.fromarray(np.random.default_rng(1).integers(0, 255, (30, 40, 3), dtype=np.uint8))
    im = rgb.convert("I;16") if mode == "I;16" else rgb.convert(mode)
    path = tmp_path / f"x.{fmt.lower()}"
    im.save(path, format=fmt, **options)
    out = vision.load_image(path)
    assert out.shape == (30, 40, 3) and out.dtype == np.uint8


def test_save_png_round_trip(tmp_path):
    a = np.random.default_rng(2).integers(0, 255, (17, 23, 3), dtype=np.uint8)
    vision.save_png(tmp_path / "a.png", a)
    assert np.array_equal(vision.load_image(tmp_path / "a.png"), a)
    assert not list(tmp_path.glob(".*tmp"))  # written atomically, no temporary left


def test_twelve_megapixel_photo_reads_in_two_seconds(tmp_path):
    """A 4000×3000 photo saved by Pillow (the old pure-Python PNG decoder took ~40 s)."""
    base = np.asarray(photoshoot.photograph(Cube.random(4), "U", np.random.default_rng(4),
                                            photoshoot.Conditions.clean(400, 300)))
    big = np.asarray(Image.fromarray(base).resize((4000, 3000)))
    path = tmp_path / "big.png"
    Image.fromarray(big).save(path, compress_level=1)
    t0 = time.perf_counter()
    img = vision.load_image(path)
    assert time.perf_counter() - t0 <= 2.0
    assert img.shape == (3000, 4000, 3)
    t0 = time.perf_counter()
    photo.read_face_photo(img)
    assert time.perf_counter() - t0 <= 2.0


def _png(width: int, height: int, idat: bytes) -> bytes:
    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", idat) + chunk(b"IEND", b""))


def test_decompression_bomb_is_refused_at_once(tmp_path):
    """A 40 KB PNG whose rows of zeros would inflate to 60,000×10,000 pixels (1.8 GB)."""
    z = zlib.compressobj(9)
    row = b"\x00" * (1 + 3 * 60000)
    body = b"".join(z.compress(row) for _ in range(200)) + z.flush()
    bomb = tmp_path / "bomb.png"
    bomb.write_bytes(_png(60000, 10000, body))
    assert bomb.stat().st_size < 100_000
    t0 = time.perf_counter()
    res = CliRunner().invoke(main, ["inspect", *[f"{f}={bomb}" for f in FACES]])
    assert time.perf_counter() - t0 < 1.0
    assert res.exit_code == 2, res.output
    assert "bomb.png: refused as a decompression bomb" in res.output  # Pillow's own limit
    assert len(res.output.strip().splitlines()) == 1
    # Under Pillow's limit but over the reader's (40 megapixels): refused from the header alone.
    bomb.write_bytes(_png(8000, 6000, zlib.compress(b"\x00" * 1000)))
    t0 = time.perf_counter()
    with pytest.raises(vision.ImageError, match="bomb.png: 8000×6000 pixels is too large"):
        vision.load_image(bomb)
    assert time.perf_counter() - t0 < 0.5


def test_truncated_and_garbage_files_are_one_line_exit_2(tmp_path, ):
    rng = np.random.default_rng(5)
    image = photoshoot.photograph(Cube.random(5), "F", rng, photoshoot.Conditions.clean(200, 200))
    out = io.BytesIO()
    image.save(out, format="JPEG")
    cut = tmp_path / "cut.jpg"
    cut.write_bytes(out.getvalue()[: len(out.getvalue()) // 2])
    empty = tmp_path / "empty.png"
    empty.write_bytes(b"")
    for bad, says in ((cut, "cut.jpg: damaged or truncated image"), (empty, "empty.png: not an image file"),
                      (tmp_path / "missing.jpg", "missing.jpg: cannot read")):
        res = CliRunner().invoke(main, ["inspect", *[f"{f}={bad}" for f in FACES]])
        assert res.exit_code == 2, res.output
        assert says in res.output and "Traceback" not in res.output
        assert len(res.output.strip().splitlines()) == 1


def test_no_face_found_is_exit_1_naming_the_file(tmp_path):
    rng = np.random.default_rng(6)
    args = write_set(tmp_path, Cube.random(6), rng, photoshoot.Conditions.clean(200, 200))
    noise = tmp_path / "wall.png"
    Image.fromarray(rng.integers(90, 110, (300, 400, 3), dtype=np.uint8)).save(noise)
    args[2] = f"F={noise}"
    res = CliRunner().invoke(main, ["inspect", *args])
    assert res.exit_code == 1, res.output
    assert "wall.png: no cube face found" in res.output and "face F" in res.output
    assert len(res.output.strip().splitlines()) == 1


def _paint(path, cells, colour):
    """Paint the middle of reading-order cells of a clean (upright) face image."""
    img = vision.load_image(path).copy()
    samples = photo.read_face_photo(img)
    q = int(np.argmin(samples.deviations))
    order = photo.rotation_order(q)
    for k in cells:
        cell = int(order[k])
        a, b = cell % 3 - 1, cell // 3 - 1
        (x0, y0), (x1, y1) = samples.grid.to_image([(a - 0.4, b - 0.4), (a + 0.4, b + 0.4)])
        img[int(min(y0, y1)):int(max(y0, y1)), int(min(x0, x1)):int(max(x0, x1))] = colour
    vision.save_png(path, img)


def test_one_unreadable_sticker_is_deduced_from_the_other_faces(tmp_path):
    """A sticker painted half-way between red and orange: the other 53 fix which piece it is on, so
    the joint reading gets it right (no guess: every other colour makes an impossible cube)."""
    rng = np.random.default_rng(7)
    cube = Cube.random(7)
    write_set(tmp_path, cube, rng, photoshoot.Conditions.clean(240, 240))
    k = next(k for k in range(9) if k != 4 and cube.facelets[9 * FACES.index("F") + k] in "RL")
    scheme = photoshoot.SCHEMES["classic"]
    _paint(tmp_path / "F.png", [k], (np.array(scheme["red"]) + scheme["orange"]) // 2)
    res = CliRunner().invoke(main, ["inspect", "--json", *[str(tmp_path / f"{f}.png") for f in FACES]])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["facelets"] == cube.facelets


def test_stickers_between_two_colours_are_named_not_guessed(tmp_path):
    """Every red and orange sticker but the centres painted half-way between the two: which is which
    is then ambiguous, so the reader names stickers it is unsure of (face and number), exit 1."""
    rng = np.random.default_rng(7)
    cube = Cube.random(7)
    write_set(tmp_path, cube, rng, photoshoot.Conditions.clean(240, 240))
    scheme = photoshoot.SCHEMES["classic"]
    mix = (np.array(scheme["red"]) + scheme["orange"]) // 2
    painted = set()
    for f in FACES:
        cells = [k for k in range(9) if k != 4 and cube.facelets[9 * FACES.index(f) + k] in "RL"]
        painted.update(f"{f}{k + 1}" for k in cells)
        _paint(tmp_path / f"{f}.png", cells, mix)
    res = CliRunner().invoke(main, ["inspect", *[str(tmp_path / f"{f}.png") for f in FACES],
                                    "--debug", str(tmp_path / "seen")])
    assert res.exit_code == 1, res.output
    assert "unsure of facelet" in res.output and ".png: " in res.output
    named = {w.strip(",") for w in res.output.split() if len(w.strip(",")) == 2 and w[0] in FACES and w[1].isdigit()}
    assert named and named <= painted
    assert len(res.output.strip().splitlines()) == 1
    assert sorted(p.name for p in (tmp_path / "seen").iterdir()) == sorted(f"{f}.png" for f in FACES)


def test_json_and_debug_overlays(tmp_path):
    rng = np.random.default_rng(8)
    cube = Cube.random(8)
    args = write_set(tmp_path, cube, rng, replace(photoshoot.Conditions.clean(320, 240), roll=30, tilt=20))
    res = CliRunner().invoke(main, ["inspect", "--json", "--debug", str(tmp_path / "dbg"), *args])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["facelets"] == cube.facelets
    assert all(0.0 <= v <= 1.0 for v in doc["confidence"].values())
    assert doc["inferred"] == [] and doc["partly_seen"] == []
    for f in FACES:
        drawn = vision.load_image(tmp_path / "dbg" / f"{f}.png")
        assert drawn.shape == (240, 320, 3)
        assert (np.abs(drawn.astype(int) - vision.load_image(tmp_path / f"{f}.png")).sum(axis=2) > 60).sum() > 100


def test_which_way_is_up(tmp_path):
    """Faces turned by any angle still read as the cube (the quarter turn that makes a real cube),
    and a face turned by a quarter turn reads the same as upright."""
    cube = Cube.random(9)
    rng = np.random.default_rng(9)
    upright = write_set(tmp_path, cube, rng, photoshoot.Conditions.clean(200, 200))
    (tmp_path / "turned").mkdir()
    for arg in upright[:3]:
        face, path = arg.split("=")
        Image.open(path).rotate(90 * (FACES.index(face) + 1), expand=True).save(path)
    res = CliRunner().invoke(main, ["inspect", *upright])
    assert res.exit_code == 0, res.output
    assert cube.facelets in res.output


def test_render_then_inspect(tmp_path):
    runner = CliRunner()
    res = runner.invoke(main, ["render", "R U R' U' F2 D", str(tmp_path / "clean")])
    assert res.exit_code == 0, res.output
    files = sorted(str(p) for p in (tmp_path / "clean").iterdir())
    assert [p[-5] for p in files] == sorted(FACES)
    res = runner.invoke(main, ["inspect", *files])
    assert res.exit_code == 0, res.output
    assert Cube.from_scramble("R U R' U' F2 D").facelets in res.output
    res = runner.invoke(main, ["render", "R U R' U' F2 D", str(tmp_path / "photo"), "--style", "photo", "--seed", "2"])
    assert res.exit_code == 0, res.output
    assert len(list((tmp_path / "photo").glob("*.jpg"))) == 6
    res = runner.invoke(main, ["render", "R Q", str(tmp_path / "x")])
    assert res.exit_code == 2 and "bad CUBE" in res.output and len(res.output.strip().splitlines()) == 1


def _flood_labels(mask: np.ndarray) -> int:
    seen = np.zeros_like(mask)
    count = 0
    h, w = mask.shape
    for y in range(h):
        for x in range(w):
            if mask[y, x] and not seen[y, x]:
                count += 1
                stack = [(y, x)]
                seen[y, x] = True
                while stack:
                    cy, cx = stack.pop()
                    for ny, nx in ((cy + 1, cx), (cy - 1, cx), (cy, cx + 1), (cy, cx - 1)):
                        if 0 <= ny < h and 0 <= nx < w and mask[ny, nx] and not seen[ny, nx]:
                            seen[ny, nx] = True
                            stack.append((ny, nx))
    return count


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 25), st.integers(1, 25), st.floats(0.1, 0.9), st.integers(0, 2**32 - 1))
def test_label_regions_matches_a_flood_fill(h, w, density, seed):
    mask = np.random.default_rng(seed).uniform(size=(h, w)) < density
    labels, count = photo.label_regions(mask)
    assert count == _flood_labels(mask)
    assert ((labels >= 0) == mask).all()
    # Neighbouring set pixels share a label; every label is one region.
    assert (labels[:-1][mask[:-1] & mask[1:]] == labels[1:][mask[:-1] & mask[1:]]).all()
    assert (labels[:, :-1][mask[:, :-1] & mask[:, 1:]] == labels[:, 1:][mask[:, :-1] & mask[:, 1:]]).all()


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-0.3, 0.3), min_size=8, max_size=8))
def test_fit_homography_recovers_a_homography(noise):
    h = np.array([[100 + 40 * noise[0], 20 * noise[1], 300], [20 * noise[2], 100 + 40 * noise[3], 200],
                  [0.05 * noise[4], 0.05 * noise[5], 1.0]])
    src = np.array([(a, b) for b in (-1, 0, 1) for a in (-1, 0, 1)], float)
    dst = photo.Grid(h, ()).to_image(src)
    got = photo.fit_homography(src, dst)
    assert np.allclose(photo.Grid(got, ()).to_image(src), dst, atol=1e-6)


def test_rotation_order_turns_the_face_clockwise():
    grid = np.arange(9).reshape(3, 3)
    # A face turned a quarter turn clockwise in the image: its top row is the grid's right column.
    assert photo.rotation_order(1).tolist()[:3] == grid[:, 2].tolist()
    assert photo.rotation_order(4).tolist() == list(range(9))


# ------------------------------------------------------------------------------------------------
# Causes of failures found on the benchmark's photo sets, each with a test


def test_a_failed_lattice_does_not_use_up_the_face_stickers(tmp_path):
    """Benchmark cube 1 of seed 21 (`benchmarks/inspect_photos.py --seed 21`), rebuilt from the
    generator's state before it: two fingers over the top row and a glare patch that joins the
    middle stickers into one large region. The lattice seeded by that region fails; it used to take
    the face's real stickers with it ("no cube face found" on face B)."""
    rng = np.random.default_rng()
    rng.bit_generator.state = {"bit_generator": "PCG64", "state": {
        "state": 221282668244254708358469497799911053197, "inc": 309141390015141504862174807861076180645},
        "has_uint32": 1, "uinteger": 4031373986}
    cube = Cube.random(int(rng.integers(1 << 62)))
    args = write_set(tmp_path, cube, rng)
    res = CliRunner().invoke(main, ["inspect", *args])
    assert res.exit_code == 0, res.output
    assert cube.facelets in res.output


def _linear_samples(cube: Cube, scheme: str = "classic", cast=(1.0, 1.0, 1.0)) -> np.ndarray:
    """The 54 stickers' linear RGB under a colour cast (each photo a little brighter than the last)."""
    colours = photoshoot.SCHEMES[scheme]
    rgb = np.array([photo.srgb_to_linear(np.array(colours[photoshoot.COLOUR_OF_FACE[ch]], float))
                    for ch in cube.facelets])
    exposure = np.repeat(np.linspace(0.6, 0.9, 6), 9)[:, None]   # linear values stay under 1
    return rgb * np.asarray(cast)[None] * exposure


@pytest.mark.parametrize("wash", [0.6, 0.8, 0.9, 1.0])
def test_a_glare_washed_sticker_is_read_right_or_named(wash):
    """A yellow sticker washed towards the white centre's colour by glare (on the benchmark a yellow
    that looked white once made the reader turn two edges over): read right, or named as unsure,
    never a wrong cube."""
    for seed in (24, 25, 26):
        cube = Cube.random(seed)
        samples = _linear_samples(cube, cast=(1.0, 0.8, 0.55))  # about 3000 K, not white-balanced
        k = next(k for k in range(54) if k % 9 != 4 and cube.facelets[k] == "D")
        samples[k] = (1 - wash) * samples[k] + wash * samples[4]
        try:
            reading = vision.classify(samples)
        except vision.UnreadableFaceletError as exc:
            assert exc.facelets
            continue
        assert reading.facelets == cube.facelets


def test_balanced_labels_give_every_colour_nine_stickers():
    """The colour model labels stickers by an assignment with nine places per colour: a class made
    wide by an overexposed photo cannot take its neighbours' stickers (benchmark cube 39 of seed 24:
    the white class had taken 18 stickers)."""
    rng = np.random.default_rng(5)
    centres = np.array(vision.CENTRE_FACELETS)
    distance = rng.uniform(0, 10, (54, 6))
    distance[:, 0] *= 0.1                   # every sticker nearest to class 0
    labels = vision.balanced_labels(distance, centres, np.ones(54, bool))
    assert np.bincount(labels, minlength=6).tolist() == [9] * 6
    assert labels[centres].tolist() == list(range(6))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), skew=st.floats(0.02, 1.0), unknown=st.floats(0.0, 0.3))
def test_balanced_labels_cost_what_the_hungarian_method_on_all_54_places_costs(seed, skew, unknown):
    """The transportation solver behind the labels is optimal: its total equals that of the
    Hungarian method on the 54 × 54 problem with each class's nine places as columns."""
    rng = np.random.default_rng(seed)
    centres = np.array(vision.CENTRE_FACELETS)
    distance = rng.uniform(0, 10, (54, 6))
    distance[:, rng.integers(6)] *= skew            # one wide class that would take too many
    known = rng.random(54) >= unknown
    labels = vision.balanced_labels(distance, centres, known)
    assert np.bincount(labels, minlength=6).tolist() == [9] * 6
    assert labels[centres].tolist() == list(range(6))
    cost = np.where(known[:, None], distance, 0.0) ** 2
    places = np.repeat(cost, 9, axis=1)
    places[centres] = np.inf
    for c, k in enumerate(centres):
        places[k, 9 * c:9 * c + 9] = 0.0
    reference = vision.hungarian(places) // 9
    ours, best = cost[np.arange(54), labels].sum(), cost[np.arange(54), reference].sum()
    assert ours <= best + 1e-9 * max(1.0, best)


def test_a_face_whose_way_up_the_cube_does_not_settle_is_read_as_shown_with_a_warning(tmp_path):
    """Benchmark cube 9 of seed 1: its D face turned by a half turn makes a valid cube too (its
    corners match in pairs), so only the photo's up can tell; the reader reads it as shown and says
    so (a warning on stderr, `warnings` in --json), instead of answering silently."""
    cube = Cube.from_facelets("DDDUUUBRFRBLRRDULRDUDRFFLLLBUFFDBFDBLFRBLDRLUBBFFBRULU")
    rng = np.random.default_rng(1)
    args = write_set(tmp_path, cube, rng, photoshoot.Conditions.clean(240, 240))
    res = CliRunner().invoke(main, ["inspect", "--json", *args])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["facelets"] == cube.facelets
    assert any(w.startswith("face D was read with its top at the top") for w in doc["warnings"])
    d_path = tmp_path / "D.png"
    Image.open(d_path).rotate(180).save(d_path)   # the D photo taken upside down
    res = CliRunner().invoke(main, ["inspect", *args])
    assert res.exit_code == 0
    assert cube.facelets not in res.output and "warning: face D" in res.output


def test_point_groups_split_a_sticker_from_the_finger_over_it():
    """Half a white sticker under a finger: the two groups are the sticker's colour and the
    finger's, the larger first; a group under a fifth of the points is none."""
    rng = np.random.default_rng(3)
    white = photo.srgb_to_linear(np.array([235.0, 235.0, 225.0]))
    finger = photo.srgb_to_linear(np.array([200.0, 160.0, 60.0]))
    points = np.vstack([white + rng.normal(0, 0.01, (50, 3)), finger + rng.normal(0, 0.01, (31, 3))])
    groups = photo.point_groups(rng.permutation(points))
    assert np.allclose(groups[0], white, atol=0.02) and np.allclose(groups[1], finger, atol=0.02)
    few = photo.point_groups(np.vstack([np.repeat(white[None], 75, 0), np.repeat(finger[None], 6, 0)]))
    assert np.allclose(few[0], white) and np.isnan(few[1]).all()


def test_a_partly_covered_sticker_is_read_from_its_visible_part():
    """Benchmark cube 87 of seed 1: fingers over edge stickers, so that the darker part each was
    sampled from was finger. Such a sticker is not one colour (or unlike every colour): with nothing
    else the cube must decide it, and with four of them it often cannot (unsure, exit 1). The group
    of its points that is sticker settles it, and the reading says which stickers it read from a
    part."""
    finger = photo.srgb_to_linear(np.array([200.0, 160.0, 60.0]))
    covered = [9 * f + 1 for f in range(4)]   # the top edge sticker of U, R, F and D
    spread = np.zeros(54)
    spread[covered] = 1.0                     # not one colour
    left_open = 0
    for seed in range(30, 40):
        cube = Cube.random(seed)
        samples = _linear_samples(cube)
        parts = np.full((54, 2, 3), np.nan)
        parts[:, 0] = samples
        for k in covered:
            parts[k, 1] = finger * np.linspace(0.6, 0.9, 6)[k // 9]   # the photo's exposure
            samples[k] = parts[k, 1]
        try:
            assert vision.classify(samples, spread=spread).facelets == cube.facelets
        except vision.UnreadableFaceletError:
            left_open += 1
        reading = vision.classify(samples, spread=spread, parts=parts)
        assert reading.facelets == cube.facelets
        assert set(reading.partly_seen) == {vision.facelet_name(k) for k in covered}
        assert not set(reading.inferred) & set(reading.partly_seen)
    assert left_open >= 5


@pytest.mark.parametrize("seed", range(40, 46))
def test_a_centre_washed_by_glare_does_not_swap_two_colours(seed):
    """Benchmark cube 65 of seed 1: glare over most of the red centre made it pink, the first labels
    (by chromaticity against the centres) handed red's stickers to orange's centre and orange's to
    red's, and the five rounds kept that labelling (nine stickers refused as contradicting the cube).
    Exchanging the two classes' stickers fits better, and the cube is read right; without the
    exchange (a centre never counted as far from its class) it is not."""
    cube = Cube.random(seed)
    samples = _linear_samples(cube, scheme="budget", cast=(1.0, 0.85, 0.7))   # red and orange close
    red_centre = 9 * FACES.index("R") + 4
    samples[red_centre] = samples[red_centre] + 0.25 * np.array([1.0, 0.85, 0.7]) * samples[red_centre].max()
    assert vision.classify(samples).facelets == cube.facelets
    try:
        unexchanged = vision.classify(samples, replace(vision.DEFAULT, centre_outlier=np.inf)).facelets
    except vision.InvalidCubeError:
        unexchanged = None
    assert unexchanged != cube.facelets


def test_a_face_read_from_its_second_lattice_says_so():
    """When the most face-like lattice of a photo makes no cube (a chequered cloth beside the face)
    and another lattice of that photo does, the answer carries a warning naming the face: a second
    lattice that made a confident but wrong cube would otherwise be given silently."""
    cube = Cube.random(77)
    samples = _linear_samples(cube)
    grid = photo.Grid(np.eye(3), ())
    upright = (0.0, 90.0, 180.0, 90.0)
    faces = {f: photo.FaceSamples(grid, samples[9 * i:9 * i + 9], np.zeros(9), upright)
             for i, f in enumerate(FACES)}
    cloth = samples[9:18].copy()
    cloth[[0, 2, 4, 6, 8]] = samples[18 + 4]          # a chequer of the F centre's colour
    cloth[[1, 3, 5, 7]] = samples[4]                   # and of the U centre's
    found = {f: [faces[f]] for f in FACES}
    found["R"] = [photo.FaceSamples(grid, cloth, np.zeros(9), upright), faces["R"]]
    reading = vision.read_samples(found)
    assert reading.facelets == cube.facelets
    assert any("face R was read from another grid" in w for w in reading.warnings)
    assert not vision.read_samples({f: [faces[f]] for f in FACES}).warnings


def test_the_stickers_beyond_a_rim_settle_a_face_the_cube_leaves_open():
    """After R U2 D2, face R read a quarter turn off is a valid cube too. With R's photo upright in
    the wrong turn the reader takes that turn (with a warning); the first rows of the faces next to
    R, seen beyond its rim, say which turn is right, and the reader takes that one (still with a
    warning, since rim stickers are small)."""
    cube = Cube.from_scramble("R U2 D2")
    samples = _linear_samples(cube)
    grid = photo.Grid(np.eye(3), ())
    r = FACES.index("R")

    def faces(with_rim: bool) -> dict:
        out = {}
        for i, f in enumerate(FACES):
            deviations = (90.0, 0.0, 90.0, 180.0) if f == "R" else (0.0, 90.0, 180.0, 90.0)
            rim = samples[list(vision.RIM_NEIGHBOURS[r])] if f == "R" and with_rim else None
            out[f] = [photo.FaceSamples(grid, samples[9 * i:9 * i + 9], np.zeros(9), deviations, None, rim)]
        return out

    guessed = vision.read_samples(faces(with_rim=False))
    assert guessed.facelets != cube.facelets and guessed.warnings
    settled = vision.read_samples(faces(with_rim=True))
    assert settled.facelets == cube.facelets
    assert any(w.startswith("face R turned by") and "beyond the rims rule that out" in w for w in settled.warnings)


def test_rim_samples_of_a_tilted_photo_vote_for_the_true_turn(tmp_path):
    """A clean photo set taken 30° off head on: the stickers seen beyond the rims vote for each
    face's true turn and never for a wrong one."""
    rng = np.random.default_rng(12)
    cube = Cube.random(12)
    conditions = replace(photoshoot.Conditions.clean(640, 480), tilt=30, tilt_azimuth=35)
    write_set(tmp_path, cube, rng, conditions)
    found = {f: photo.read_face_candidates(vision.load_image(tmp_path / f"{f}.png")) for f in FACES}
    reading = vision.read_samples(found)
    assert reading.facelets == cube.facelets
    used = {f: next(s for s in found[f] if s.grid is reading.grids[f]) for f in FACES}
    votes = vision.rim_votes(used, reading)
    assert sum(right for _f, _t, right, _w in votes) >= 6
    assert sum(wrong for _f, _t, _r, wrong in votes) == 0

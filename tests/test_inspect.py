"""Sticker reading from rendered face images, and the `rubikbot inspect` command."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from rubikbot.cli import main
from rubikbot.cube import FACES, Cube
from rubikbot.sensing import vision


@pytest.fixture(scope="module")
def rendered():
    """Six face images of a rendered random cube (pybullet TinyRenderer), under a warm light."""
    from rubikbot.backends.pybullet import geometry as g
    from rubikbot.backends.pybullet.camera import Camera, Lighting
    from rubikbot.backends.pybullet.cube import PhysicalCube
    from rubikbot.backends.pybullet.world import World

    cube = Cube.random(7)
    with World() as w:
        pc = PhysicalCube(w, [0, 0, 1.0])
        pc.set_facelet_poses(g.poses_from_facelets(cube.facelets))
        images = {}
        for k, f in enumerate(FACES):
            up = [g.UPS[f], g.right_of(f), -g.UPS[f]][k % 3]  # the crop is turned upright by face_view
            cam = Camera(w, pc.world_point(g.NORMALS[f] * 0.25), pc.world_point([0, 0, 0]), up=up,
                         width=96, height=96, lighting=Lighting(direction=(0.3, -0.5, 1.0),
                                                                colour=(1.0, 0.9, 0.75)))
            images[f] = cam.face_view(cam.render(), pc, f)
    return cube, images


def test_reads_rendered_cube(rendered):
    cube, images = rendered
    assert vision.read_faces(images).facelets == cube.facelets


def _paint(images, cells, value=20):
    """Copies of the face images with the given cells (face, row, col) painted dark grey (too dark
    to read, still lighter than the plastic around it)."""
    out = dict(images)
    for f, row, col in cells:
        img = out[f].copy()
        h, w, _ = img.shape
        img[row * h // 3 + 2:(row + 1) * h // 3 - 2, col * w // 3 + 2:(col + 1) * w // 3 - 2] = value
        out[f] = img
    return out


def test_hidden_sticker_the_cube_decides_is_read_and_reported(rendered):
    """One sticker no photo shows (F7 painted dark) is fixed by the other 53 (each colour nine
    times, its corner a real piece): read right, and listed as inferred."""
    cube, images = rendered
    reading = vision.read_faces(_paint(images, [("F", 2, 0)]))
    assert reading.facelets == cube.facelets
    assert reading.inferred == ("F7",)


def test_hidden_stickers_the_cube_leaves_open_are_named_not_guessed(rendered):
    """Two whole corners hidden (UFL: U7 F1 L3, DRB: D9 R9 B7): the two corners can be twisted
    against each other, so the reader names hidden stickers and does not guess."""
    _cube, images = rendered
    hidden = {"U7", "F1", "L3", "D9", "R9", "B7"}
    with pytest.raises(vision.UnreadableFaceletError) as info:
        vision.read_faces(_paint(images, [("U", 2, 0), ("F", 0, 0), ("L", 0, 2), ("D", 2, 2), ("R", 2, 2),
                                          ("B", 2, 0)]))
    assert info.value.facelets and set(info.value.facelets) <= hidden
    assert "too dark" in str(info.value)


def test_png_round_trip(tmp_path, rendered):
    _cube, images = rendered
    path = tmp_path / "f.png"
    vision.save_png(path, images["U"])
    assert np.array_equal(vision.load_image(path), images["U"])


def save_faces(folder, images, names=FACES) -> list[str]:
    """Each face image as folder/<name>.png, in URFDLB order; the paths."""
    paths = []
    for f, n in zip(FACES, names):
        p = folder / f"{n}.png"
        vision.save_png(p, images[f])
        paths.append(str(p))
    return paths


def test_inspect_command(tmp_path, rendered):
    cube, images = rendered
    paths = save_faces(tmp_path, images)
    runner = CliRunner()
    res = runner.invoke(main, ["inspect", *paths])
    assert res.exit_code == 0, res.output
    assert cube.facelets in res.output
    # named by face, in any order, JSON
    res = runner.invoke(main, ["inspect", "--json", *[f"{f}={p}" for f, p in zip(FACES, paths)][::-1]])
    assert res.exit_code == 0, res.output
    assert f'"facelets": "{cube.facelets}"' in res.output


def test_inspect_bad_input(tmp_path):
    runner = CliRunner()
    res = runner.invoke(main, ["inspect", "a.png", "b.png"])
    assert res.exit_code == 2 and "six face images" in res.output
    bad = tmp_path / "x.png"
    bad.write_bytes(b"not an image")
    res = runner.invoke(main, ["inspect", *[f"{f}={bad}" for f in FACES]])
    assert res.exit_code == 2 and "x.png: not an image file" in res.output
    assert "Traceback" not in res.output


@pytest.mark.parametrize("array, defect", [
    (np.zeros((3, 3)), "expected an H×W×3 colour image, got shape (3, 3)"),
    (np.zeros((5, 5, 3), dtype=np.uint8), "image of 5×5 pixels is too small"),
])
def test_bad_image_names_its_file(tmp_path, rendered, array, defect):
    _cube, images = rendered
    args = save_faces(tmp_path, images)
    bad = tmp_path / "odd.npy"
    np.save(bad, array)
    args[2] = f"F={bad}"
    res = CliRunner().invoke(main, ["inspect", *[f"{f}={a}" if "=" not in a else a
                                                 for f, a in zip(FACES, args)]])
    assert res.exit_code == 2, res.output
    assert "odd.npy" in res.output and defect in res.output
    assert "Traceback" not in res.output and len(res.output.strip().splitlines()) == 1


def test_png_whose_header_lies_about_its_size(tmp_path):
    """A PNG header claiming 200000×200000 pixels over a few bytes of data: an error naming the file,
    not a 112 GiB allocation."""
    import struct
    import zlib

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    bad = tmp_path / "huge.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 200000, 200000, 8, 2, 0, 0, 0))
                    + chunk(b"IDAT", zlib.compress(b"\x00" * 10)) + chunk(b"IEND", b""))
    with pytest.raises(vision.ImageError, match="huge.png: "):
        vision.load_image(bad)
    res = CliRunner().invoke(main, ["inspect", *[f"{f}={bad}" for f in FACES]])
    assert res.exit_code == 2 and "huge.png" in res.output and "Traceback" not in res.output


def test_npy_whose_header_lies_about_its_size(tmp_path):
    good = tmp_path / "good.npy"
    np.save(good, np.zeros((10, 10, 3), dtype=np.uint8))
    data = good.read_bytes()
    length = int.from_bytes(data[8:10], "little")
    header = data[10:10 + length].decode().replace("(10, 10, 3)", "(99999, 99999, 3)").rstrip()
    bad = tmp_path / "lie.npy"
    bad.write_bytes(data[:10] + (header.ljust(length - 1) + "\n").encode() + data[10 + length:])
    with pytest.raises(vision.ImageError, match="lie.npy: "):
        vision.load_image(bad)


def test_a_file_named_after_another_face_is_not_silently_used(tmp_path, rendered):
    """Six files in URFDLB order where one is named after a different face (x.png ... U.png): which
    face U.png shows is ambiguous, so it is refused rather than read as B."""
    _cube, images = rendered
    paths = save_faces(tmp_path, images, names=["x", "R", "F", "D", "L", "U"])
    res = CliRunner().invoke(main, ["inspect", *paths])
    assert res.exit_code == 2, res.output
    assert "U.png is named after face U but stands where B goes" in res.output
    assert len(res.output.strip().splitlines()) == 1

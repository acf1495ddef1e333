"""`rubikbot inspect IMAGE...`: read a cube's facelets from six face images."""

from __future__ import annotations

from pathlib import Path

import click

from rubikbot.console import die

FACES = "URFDLB"


def _assign(images: tuple[str, ...]) -> dict[str, Path]:
    """Map faces to files: `U=up.png` pairs, files named after the face (`U.png`), or URFDLB order."""
    named: dict[str, Path] = {}
    plain: list[Path] = []
    for item in images:
        if "=" in item and item.split("=", 1)[0].upper() in FACES and len(item.split("=", 1)[0]) == 1:
            face, path = item.split("=", 1)
            face = face.upper()
            if face in named:
                die(f"face {face} is given twice")
            named[face] = Path(path)
        else:
            plain.append(Path(item))
    if named and plain:
        stems = {p.stem.upper(): p for p in plain}
        if not all(len(s) == 1 and s in FACES for s in stems):
            die("give either FACE=FILE for every image or six files in URFDLB order, not a mixture")
    if not named:
        stems = {p.stem.upper(): p for p in plain}
        if len(plain) == 6 and set(stems) == set(FACES):
            return {f: stems[f] for f in FACES}
        if len(plain) != 6:
            die(f"expected six face images (URFDLB order, or FACE=FILE), got {len(plain)}")
        for face, p in zip(FACES, plain):
            stem = p.stem.upper()
            if len(stem) == 1 and stem in FACES and stem != face:
                die(f"{p} is named after face {stem} but stands where {face} goes in URFDLB order: "
                    "reorder the files or give FACE=FILE")
        return dict(zip(FACES, plain))
    for p in plain:
        face = p.stem.upper()
        if face in named:
            die(f"face {face} is given twice")
        named[face] = p
    missing = [f for f in FACES if f not in named]
    if missing:
        die(f"no image for face{'s' if len(missing) > 1 else ''} {', '.join(missing)}")
    return named


@click.command()
@click.argument("images", nargs=-1, required=True)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document.")
def inspect(images: tuple[str, ...], as_json: bool) -> None:
    """Read the stickers of six face images into a validated facelet string.

    IMAGE is a PNG, binary PPM or .npy file showing one face head on, upright in the facelet reading
    order (U seen from above with B at the top, D from below with F at the top, side faces with U at
    the top), on a background that is not a sticker colour. Give six files in URFDLB order, files
    named after their face (U.png ... B.png), or FACE=FILE pairs. A sticker that cannot be read is
    an error naming it (e.g. F7), never a guess.

    \b
    Examples:
      rubikbot inspect U.png R.png F.png D.png L.png B.png
      rubikbot inspect F=front.png U=top.png R=right.png D=bottom.png L=left.png B=back.png --json
    """
    from rubikbot.console import print_json, stdout_console
    from rubikbot.cube import InvalidCubeError
    from rubikbot.sensing import vision

    files = _assign(images)
    loaded = {}
    for face, path in files.items():
        try:
            loaded[face] = vision.load_image(path)
        except vision.ImageError as exc:
            die(str(exc))
    try:
        reading = vision.read_faces(loaded)
    except vision.UnreadableFaceletError as exc:
        die(str(exc), exit_code=1)
    except InvalidCubeError as exc:
        die(f"the stickers read do not make a valid cube: {exc}", exit_code=1)
    except vision.ImageError as exc:
        die(f"{files[exc.face]}: {exc}" if exc.face in files else str(exc))
    if as_json:
        print_json({"facelets": reading.facelets, "images": {f: str(p) for f, p in files.items()},
                    "min_margin": round(float(reading.margins.min()), 3),
                    "max_distance": round(float(reading.distances.max()), 4)})
        return
    console = stdout_console()
    console.print(reading.facelets)
    for k, face in enumerate(FACES):
        row = reading.facelets[9 * k:9 * k + 9]
        console.print(f"  {face}: {row[0:3]} {row[3:6]} {row[6:9]}   ({files[face]})")

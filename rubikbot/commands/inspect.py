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
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document: facelets and a confidence per sticker.")
@click.option("--debug", "debug_dir", type=click.Path(file_okay=False), default=None,
              help="Write each image with the grid found and the colours read drawn on it into DIR.")
def inspect(images: tuple[str, ...], as_json: bool, debug_dir: str | None) -> None:
    """Read the stickers of six face photos into a validated facelet string.

    IMAGE is a photo of one face (JPEG, PNG, WebP, TIFF, BMP, PPM or a .npy array; the EXIF
    orientation is applied), taken from up to 35° off head on, with the face filling 15-90 % of the
    picture's shorter side, on any background. Give six files in URFDLB order, files named after their
    face (U.jpg ... B.jpg), or FACE=FILE pairs. Which way is up: each face is read in the quarter turn
    that makes the six faces a real cube; when two would, the one nearest the picture's up if that is
    within 35° (else exit 1, asking for an upright photo; see docs/inspect.md). A sticker it is unsure of is an error naming the face and the
    sticker (e.g. F7), exit 1, never a guess; so is a photo in which no face is found.

    \b
    Examples:
      rubikbot inspect U.jpg R.jpg F.jpg D.jpg L.jpg B.jpg
      rubikbot inspect F=front.jpg U=top.jpg R=right.jpg D=bottom.jpg L=left.jpg B=back.jpg --json
      rubikbot inspect photos/*.jpg --debug seen/      # what the reader saw, drawn on each photo
      rubikbot render "R U R' U'" faces/ && rubikbot inspect faces/*.png
    """
    from rubikbot.console import EXIT_FAILED, print_json, stdout_console
    from rubikbot.cube import InvalidCubeError
    from rubikbot.sensing import photo, vision

    files = _assign(images)
    if debug_dir is not None:
        debug = Path(debug_dir)
        if debug.exists() and not debug.is_dir():
            die(f"--debug {debug}: not a directory")
    loaded = {}
    for face in FACES:
        try:
            loaded[face] = vision.load_image(files[face])
        except vision.ImageError as exc:
            die(str(exc))
    found: dict[str, list[photo.FaceSamples]] = {}
    failure: tuple[str, int] | None = None
    for face in FACES:
        try:
            found[face] = photo.read_face_candidates(vision.checked_rgb(loaded[face]))
        except vision.ImageError as exc:
            die(f"{files[face]}: {exc}")
        except photo.NoFaceFoundError:
            failure = failure or (f"{files[face]}: no cube face found (no 3×3 grid of stickers; "
                                  f"face {face})", EXIT_FAILED)
    reading = flagged = None
    if failure is None:
        try:
            reading = vision.read_samples(found)
        except vision.UnreadableFaceletError as exc:
            flagged = exc
            failure = (f"{_files_of(exc.facelets, files)}{exc}", EXIT_FAILED)
        except InvalidCubeError as exc:
            failure = (f"the stickers read do not make a valid cube: {exc}", EXIT_FAILED)
    if debug_dir is not None:
        _write_debug(Path(debug_dir), loaded, found, reading, flagged)
    if failure is not None:
        die(*failure)
    assert reading is not None
    if as_json:
        print_json({"facelets": reading.facelets, "images": {f: str(p) for f, p in files.items()},
                    "confidence": {vision.facelet_name(k): round(float(reading.confidence[k]), 4)
                                   for k in range(54)},
                    "min_confidence": round(float(reading.confidence.min()), 4),
                    "inferred": list(reading.inferred),
                    "partly_seen": list(reading.partly_seen),
                    "warnings": list(reading.warnings),
                    "quarter_turns": reading.turns,
                    "outlines": {f: [[round(float(v), 1) for v in p] for p in reading.grids[f].outline()]
                                 for f in FACES}})
        return
    for warning in reading.warnings:
        click.echo(f"warning: {warning}", err=True)
    console = stdout_console()
    console.print(reading.facelets)
    for k, face in enumerate(FACES):
        row = reading.facelets[9 * k:9 * k + 9]
        low = float(reading.confidence[9 * k:9 * k + 9].min())
        console.print(f"  {face}: {row[0:3]} {row[3:6]} {row[6:9]}   ({files[face]}; lowest confidence {low:.2f})")
    if reading.inferred:
        console.print(f"  not seen in the photos, read from the rest of the cube: {', '.join(reading.inferred)}")
    if reading.partly_seen:
        console.print(f"  partly covered, read from the part that is one colour: {', '.join(reading.partly_seen)}")


def _files_of(names: list[str], files: dict[str, Path]) -> str:
    faces = sorted({n[0] for n in names if n[:1] in files}, key=FACES.index)
    return "".join(f"{files[f]}: " for f in faces[:1])


def _write_debug(folder: Path, loaded, found, reading, flagged) -> None:
    """Each image with its grid and the colours read (or the stickers in doubt) as DIR/<face>.png."""
    from rubikbot.files import output_problem
    from rubikbot.sensing import photo, vision

    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        die(f"--debug {folder}: cannot create ({exc.strerror or exc})")
    for face in FACES:
        target = folder / f"{face}.png"
        problem = output_problem(target)
        if problem is not None or (target.exists() and not target.is_file()):
            die(f"--debug: {problem or f'{target} is not a regular file'}")
        candidates = found.get(face)
        grid = candidates[0].grid if candidates else None
        letters = confidence = None
        turns = 0
        if reading is not None:
            k = FACES.index(face)
            letters = reading.facelets[9 * k:9 * k + 9]
            confidence = reading.confidence[9 * k:9 * k + 9]
            turns = reading.turns.get(face, 0)
            grid = reading.grids.get(face, grid)
        elif flagged is not None:
            turns = getattr(flagged, "turns", {}).get(face, 0)
        doubtful = [int(n[1:]) - 1 for n in (flagged.facelets if flagged is not None else []) if n[0] == face]
        picture = photo.overlay(loaded[face], grid, turns, letters, confidence, doubtful)
        vision.save_png(target, picture)

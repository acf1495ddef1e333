"""`rubikbot render CUBE DIR`: write the six face images of a cube that `rubikbot inspect` reads."""

from __future__ import annotations

from pathlib import Path

import click

from rubikbot.console import die

FACES = "URFDLB"


@click.command()
@click.argument("cube")
@click.argument("folder", type=click.Path(file_okay=False))
@click.option("--style", type=click.Choice(["clean", "photo"]), default="clean", show_default=True,
              help="clean: head on, even light, plain background. photo: a phone photo with a random angle, "
                   "rotation, clutter, fingers, light colour, shadows, glare, noise and JPEG artefacts.")
@click.option("--seed", type=click.IntRange(0, 2**63 - 1), default=0, show_default=True,
              help="Seed of the random conditions (photo style) and of each sticker's small colour variation.")
@click.option("--format", "fmt", type=click.Choice(["png", "jpg"]), default=None,
              help="File format [default: png for clean, jpg for photo].")
@click.option("--size", type=click.IntRange(64, 4096), default=None,
              help="Shorter side of the images in pixels [default: 480 clean, per photo for photo].")
def render(cube: str, folder: str, style: str, seed: int, fmt: str | None, size: int | None) -> None:
    """Render the six faces of CUBE as images DIR/U.png ... DIR/B.png.

    CUBE is a scramble or 54 facelets, as for `solve`. The faces are drawn as a camera sees them,
    each in the facelet reading orientation (U seen from above with B at the top, D from below with F
    at the top, the side faces with U at the top); the colours are the standard scheme (U white, R red,
    F green, D yellow, L orange, B blue). `rubikbot inspect DIR/*` reads them back.

    \b
    Examples:
      rubikbot render "R U R' U'" faces/ && rubikbot inspect faces/*.png
      rubikbot render SCRAMBLE photos/ --style photo --seed 3
    """
    from dataclasses import replace

    import numpy as np

    from rubikbot.console import print_json
    from rubikbot.cube import InvalidCubeError, InvalidMoveError, as_cube
    from rubikbot.files import atomic_path, output_problem
    from rubikbot.sensing import photoshoot

    try:
        state = as_cube(cube)
    except (InvalidCubeError, InvalidMoveError) as exc:
        die(f"bad CUBE {cube!r}: {exc}")
    target = Path(folder)
    if target.exists() and not target.is_dir():
        die(f"{target} is not a directory")
    fmt = fmt or ("png" if style == "clean" else "jpg")
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        die(f"cannot create {target}: {exc.strerror or exc}")
    paths = {f: target / f"{f}.{fmt}" for f in FACES}
    for path in paths.values():
        problem = output_problem(path)
        if problem is None and path.exists() and not path.is_file():
            problem = f"{path} is not a regular file"
        if problem is not None:
            die(problem)
    rng = np.random.default_rng(seed)
    if style == "clean":
        side = size or 480
        base = photoshoot.Conditions.clean(side, side)
        shots = {f: (photoshoot.photograph(state, f, rng, base), base) for f in FACES}
    else:
        shots = photoshoot.photo_set(state, rng)
        if size:
            shots = {f: _resized(im, c, size) for f, (im, c) in shots.items()}
    for f, (image, conditions) in shots.items():
        if fmt == "png":
            conditions = replace(conditions, jpeg_quality=None)
        elif conditions.jpeg_quality is None:
            conditions = replace(conditions, jpeg_quality=92)
        with atomic_path(paths[f]) as tmp:
            tmp.write_bytes(photoshoot.encode(image, conditions, fmt="png" if fmt == "png" else "jpeg"))
    print_json({"facelets": state.facelets, "images": {f: str(p) for f, p in paths.items()}, "style": style,
                "seed": seed})


def _resized(image, conditions, side: int):
    from PIL import Image

    scale = side / min(image.size)
    return image.resize((round(image.width * scale), round(image.height * scale)), Image.Resampling.LANCZOS), conditions

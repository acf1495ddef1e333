"""How well `rubikbot inspect` reads phone photos: a seeded synthetic photo set, read through files.

Each cube is a random state photographed six times (`rubikbot.sensing.photoshoot.photo_set`): one
room per cube (light colour 2700–6500 K, white balance that removes only part of the cast, sticker
scheme of one of three brands), and per photo its own framing (face 15–90 % of the shorter side, up
to 35° off head on, any in-plane rotation), clutter, fingers at the face's edges, shadows, glare,
exposure, noise, blur, JPEG quality 60–95 and EXIF orientation. Every photo is written to a file
and read back by `load_image` + `read_faces`, as `rubikbot inspect` does.

    python benchmarks/inspect_photos.py --cubes 100 --seed 1
    python benchmarks/inspect_photos.py --cubes 5 --save photos/      # keep the photos to look at
    python benchmarks/inspect_photos.py --photos photos/             # read a kept set again (no drawing)
    python benchmarks/inspect_photos.py --libraries                  # numpy against OpenCV / scikit-image

Prints the fraction of cubes read exactly, the refusals (exit 1: the reader named a face and sticker
it was unsure of), any wrong answer given without a warning (the target is none), the time per face
image, and how often the stickers seen beyond a face's rim vote for its true turn against a wrong
one (what a reading whose turn the cube leaves open rests on).
"""

from __future__ import annotations

import argparse
import os
import collections
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rubikbot.cube import FACES, Cube, InvalidCubeError  # noqa: E402
from rubikbot.sensing import photo, photoshoot, vision  # noqa: E402


def _photo_sets(cubes: int, seed: int, folder: Path, keep: bool):
    """(cube, face → photo file) for each cube drawn from the seed, the photos written to `folder`."""
    rng = np.random.default_rng(seed)
    for n in range(cubes):
        cube = Cube.random(int(rng.integers(1 << 62)))
        shots = photoshoot.photo_set(cube, rng)
        if keep:
            (folder / f"cube{n:03d}.txt").write_text(cube.facelets + "\n")
        paths = {}
        for f, (image, conditions) in shots.items():
            data = photoshoot.encode(image, conditions)
            path = folder / f"cube{n:03d}_{f}.{'jpg' if conditions.jpeg_quality else 'png'}"
            path.write_bytes(data)
            paths[f] = path
        yield cube, paths


def _saved_sets(folder: Path):
    """(cube, face → photo file) for each cube a `--save` run left in `folder`."""
    for text in sorted(folder.glob("cube*.txt")):
        paths = {f: next(folder.glob(f"{text.stem}_{f}.*")) for f in FACES}
        yield Cube.from_facelets(text.read_text().strip()), paths


def run(cubes: int, seed: int, save: Path | None, verbose: bool = False, photos: Path | None = None) -> int:
    exact = refused = wrong = warned = warned_wrong = 0
    reasons: collections.Counter[str] = collections.Counter()
    image_times: list[float] = []
    cpu_times: list[float] = []
    labels: list[str] = []       # which cube and face each time is of
    votes: collections.Counter[str] = collections.Counter()   # rim votes, true turn against wrong ones
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        folder = save or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        sets = _saved_sets(photos) if photos else _photo_sets(cubes, seed, folder, bool(save))
        n = -1
        for n, (cube, paths) in enumerate(sets):
            try:
                found = {}
                for f in FACES:
                    t0, c0 = time.perf_counter(), time.process_time()
                    img = vision.load_image(paths[f])
                    found[f] = photo.read_face_candidates(img)
                    image_times.append(time.perf_counter() - t0)
                    cpu_times.append(time.process_time() - c0)
                    labels.append(f"cube {n} face {f}")
                t0, c0 = time.perf_counter(), time.process_time()
                reading = vision.read_samples(found)
                image_times[-1] += time.perf_counter() - t0  # the joint step, charged to the last image
                cpu_times[-1] += time.process_time() - c0
                labels[-1] += f" with the joint step ({time.process_time() - c0:.3f} s CPU)"
            except photo.NoFaceFoundError as exc:
                if verbose:
                    print(f"  cube {n}: face {f}: {exc}", flush=True)
                refused += 1
                reasons[f"no face found ({exc})"] += 1
                continue
            except InvalidCubeError as exc:
                refused += 1
                if verbose:
                    print(f"  cube {n}: {exc}", flush=True)
                kind = str(exc).split(":")[0].split(" (")[0][:60]
                reasons[kind if isinstance(exc, vision.UnreadableFaceletError) else f"invalid cube: {kind}"] += 1
                continue
            diff = [vision.facelet_name(k) for k in range(54) if reading.facelets[k] != cube.facelets[k]]
            if reading.warnings:
                warned += 1
                warned_wrong += bool(diff)
                if verbose or diff:
                    print(f"  cube {n}: {'wrong' if diff else 'right'}, with a warning: {reading.warnings[0]}",
                          flush=True)
            if not diff:
                exact += 1
                used = {f: next(s for s in found[f] if s.grid is reading.grids[f]) for f in FACES}
                for _face, _turn, right, wrong_votes in vision.rim_votes(used, reading):
                    votes[("right" if not wrong_votes else "mixed") if right else ("wrong" if wrong_votes else "none")] += 1
            elif not reading.warnings:
                wrong += 1
                print(f"  WRONG without warning: cube {n}: {', '.join(diff)}", flush=True)
            if (n + 1) % 10 == 0:
                print(f"  {n + 1} cubes: {exact} exact, {refused} refused, {wrong} wrong", flush=True)
    total = time.perf_counter() - started
    t = np.array(image_times)
    cubes = n + 1
    if not cubes:
        print("no photo sets", file=sys.stderr)
        return 2
    source = f"photos of {photos}" if photos else f"seed {seed}"
    print(f"\n{cubes} cubes ({6 * cubes} photos), {source}, {total:.0f} s in all")
    print(f"read exactly: {exact}/{cubes} = {100 * exact / cubes:.1f} %")
    print(f"refused with a named face and sticker (exit 1): {refused} = {100 * refused / cubes:.1f} %")
    for reason, count in reasons.most_common():
        print(f"    {count} × {reason}")
    print(f"answered with a warning (a face's way up taken from its picture, or a face read from another "
          f"grid in it): {warned}, of which wrong: {warned_wrong}")
    print(f"wrong without a warning: {wrong}")
    if votes:
        print(f"rim votes, each face's true turn against each wrong one ({sum(votes.values())} comparisons in "
              f"the cubes read exactly): for the true turn only {votes['right']}, for the wrong one only "
              f"{votes['wrong']}, both {votes['mixed']}, none {votes['none']}")
    if len(t):
        c = np.array(cpu_times)
        print(f"time per face image (load + find + sample, joint step on the last): median {np.median(t):.3f} s, "
              f"p95 {np.percentile(t, 95):.3f} s, max {t.max():.3f} s wall; CPU median {np.median(c):.3f} s, "
              f"p95 {np.percentile(c, 95):.3f} s, max {c.max():.3f} s")
        print(f"slowest: {labels[int(np.argmax(c))]}, {c.max():.3f} s CPU")
        print(f"load average during the run: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    return 0


def libraries(seed: int) -> int:
    """The image operations the reader needs, in numpy and in OpenCV / scikit-image, on the working
    copies of benchmark photos."""
    rng = np.random.default_rng(seed)
    cube = Cube.random(seed)
    works = []
    for _ in range(6):
        image, _c = photoshoot.photo_set(cube, rng)["F"]
        works.append(photo.working_copy(np.asarray(image))[0])
    s = photo.DEFAULT_FINDER

    def mask_of(work):
        value = photo.brightness(work)
        local = photo.max_filter(value, int(s.window * min(work.shape[:2])))
        return (value >= s.gap_ratio * local) & (photo.colour_gradient(work) < s.edge)

    masks = [mask_of(w) for w in works]

    def timed(fn, items, repeat=3):
        best = np.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            for it in items:
                fn(it)
            best = min(best, (time.perf_counter() - t0) / len(items))
        return best

    rows = [("numpy: label_regions", timed(photo.label_regions, masks)),
            ("numpy: max_filter + colour_gradient",
             timed(lambda w: (photo.max_filter(photo.brightness(w), 36), photo.colour_gradient(w)), works)),
            ("numpy: whole find_grid", timed(photo.find_grid, works))]
    try:
        import cv2

        rows += [("opencv: connectedComponentsWithStats",
                  timed(lambda m: cv2.connectedComponentsWithStats(m.astype(np.uint8), connectivity=4), masks)),
                 ("opencv: dilate + Sobel", timed(lambda w: (cv2.dilate(w.max(axis=2), np.ones((36, 36), np.uint8)),
                                                             cv2.Sobel(w, cv2.CV_16S, 1, 0)), works))]
    except ImportError:
        rows.append(("opencv-python-headless", "not installed"))
    try:
        from skimage import filters, measure, morphology

        rows += [("scikit-image: measure.label + regionprops",
                  timed(lambda m: measure.regionprops(measure.label(m, connectivity=1)), masks)),
                 ("scikit-image: dilation + sobel",
                  timed(lambda w: (morphology.dilation(w.max(axis=2), np.ones((36, 36), bool)),
                                   filters.sobel(w[:, :, 0])), works))]
    except ImportError:
        rows.append(("scikit-image", "not installed"))
    print(f"per working copy ({works[0].shape[1]}×{works[0].shape[0]} px), best of 3:")
    for name, t in rows:
        print(f"  {name:45s} {t if isinstance(t, str) else f'{1000 * t:7.1f} ms'}")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cubes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--save", type=Path, help="keep the photos in this folder")
    ap.add_argument("--photos", type=Path, help="read the photos a --save run kept instead of drawing new ones")
    ap.add_argument("--verbose", action="store_true", help="print every refusal")
    ap.add_argument("--libraries", action="store_true", help="time numpy against OpenCV and scikit-image")
    args = ap.parse_args()
    if args.libraries:
        return libraries(args.seed)
    if args.photos and not args.photos.is_dir():
        ap.error(f"--photos {args.photos}: not a directory")
    return run(args.cubes, args.seed, args.save, args.verbose, args.photos)


if __name__ == "__main__":
    sys.exit(main())

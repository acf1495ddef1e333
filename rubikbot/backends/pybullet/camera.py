"""The head camera: renders the scene with getCameraImage and cuts out the face shown to it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rubikbot.backends.pybullet import geometry as g


@dataclass(frozen=True)
class Lighting:
    """The scene light as getCameraImage's TinyRenderer sees it."""

    direction: tuple[float, float, float] = (-0.6, 0.4, 1.0)
    colour: tuple[float, float, float] = (1.0, 1.0, 1.0)
    ambient: float = 0.55
    diffuse: float = 0.5
    specular: float = 0.08


class Camera:
    """A pinhole camera at `eye` looking at `target` (world frame)."""

    def __init__(self, world, eye, target, up=(0, 0, 1), fov_deg: float = 30.0, width: int = 160,
                 height: int = 160, lighting: Lighting | None = None) -> None:
        self.world = world
        self.p = world.p
        self.eye = np.asarray(eye, dtype=float)
        self.target = np.asarray(target, dtype=float)
        self.up = np.asarray(up, dtype=float)
        self.width, self.height = width, height
        self.fov = fov_deg
        self.lighting = lighting or Lighting()
        self.near, self.far = 0.02, 3.0
        self.view = self.p.computeViewMatrix(self.eye.tolist(), self.target.tolist(), self.up.tolist())
        self.proj = self.p.computeProjectionMatrixFOV(fov_deg, width / height, self.near, self.far)
        self.renders = 0

    def render(self) -> np.ndarray:
        """An H×W×3 uint8 image of the scene."""
        L = self.lighting
        _w, _h, rgb, _depth, _seg = self.p.getCameraImage(
            self.width, self.height, self.view, self.proj, renderer=self.p.ER_TINY_RENDERER,
            lightDirection=list(L.direction), lightColor=list(L.colour), lightAmbientCoeff=L.ambient,
            lightDiffuseCoeff=L.diffuse, lightSpecularCoeff=L.specular, shadow=0,
            flags=self.p.ER_NO_SEGMENTATION_MASK)
        self.renders += 1
        return np.asarray(rgb, dtype=np.uint8).reshape(self.height, self.width, 4)[:, :, :3].copy()

    def project(self, points) -> np.ndarray:
        """Pixel coordinates (column, row) of world points."""
        v = np.asarray(self.view, dtype=float).reshape(4, 4).T
        pm = np.asarray(self.proj, dtype=float).reshape(4, 4).T
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        hom = np.hstack([pts, np.ones((len(pts), 1))])
        clip = (pm @ v @ hom.T).T
        ndc = clip[:, :3] / clip[:, 3:4]
        col = (ndc[:, 0] + 1) * 0.5 * self.width
        row = (1 - ndc[:, 1]) * 0.5 * self.height
        return np.stack([col, row], axis=1)

    def face_view(self, image: np.ndarray, cube, face: str) -> np.ndarray:
        """The part of `image` that shows `face` of `cube`, turned upright in the facelet reading order.

        The face is located by projecting its corners (where the robot knows the cube to be); the
        crop is rotated by quarter turns so that the face's reading "up" points to the top of the crop.
        """
        pitch = cube.spec.pitch
        n, up, right = g.NORMALS[face], g.UPS[face], g.right_of(face)
        half = 1.5 * pitch
        centre = n * half
        corners = [centre + half * (a * up + b * right) for a in (-1, 1) for b in (-1, 1)]
        px = self.project([cube.world_point(c) for c in corners])
        c0, r0 = np.floor(px.min(axis=0)).astype(int)
        c1, r1 = np.ceil(px.max(axis=0)).astype(int)
        c0, r0 = max(c0, 0), max(r0, 0)
        c1, r1 = min(c1, self.width), min(r1, self.height)
        if c1 - c0 < 9 or r1 - r0 < 9:
            raise ValueError(f"the {face} face is not in the camera's view")
        crop = image[r0:r1, c0:c1]
        # Which way is the face's "up" in the image? Rotate the crop until it points to the top.
        p0, p1 = self.project([cube.world_point(centre), cube.world_point(centre + up * pitch)])
        d = p1 - p0  # (column, row) direction of face-up
        if abs(d[1]) >= abs(d[0]):
            k = 0 if d[1] < 0 else 2
        else:
            k = 1 if d[0] > 0 else 3  # up points right: rotate the crop a quarter turn anticlockwise
        crop = np.rot90(crop, k)
        # After rotating, "right" must point right; a mirror means the face is seen from behind.
        return np.ascontiguousarray(crop)

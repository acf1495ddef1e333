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

    def face_view(self, image: np.ndarray, cube, face: str, size: int = 60) -> np.ndarray:
        """The face `face` of `cube` cut out of `image` and rectified: a size x size image of the face
        seen head on, upright in the facelet reading order (row 0 at the face's "up" edge, column 0
        at its left).

        Each output pixel is a point of the face plane (where the robot knows the cube to be),
        projected into the image and sampled there: an exact perspective rectification, so an oblique
        view (the PR2's head camera looks down on the cube) and a cube held slightly turned give the
        same grid of cells as a straight view.
        """
        pitch = cube.spec.pitch
        n, up, right = g.NORMALS[face], g.UPS[face], g.right_of(face)
        half = 1.5 * pitch
        centre = n * half
        u = (np.arange(size) + 0.5) / size * 2.0 - 1.0       # -1 .. 1 across the face
        rows, cols = np.meshgrid(-u, u, indexing="ij")       # row 0: +up; column 0: -right
        pts = (centre[None, None, :] + half * (rows[..., None] * up + cols[..., None] * right))
        cpos, crot = cube.core_pose()
        world = cpos + pts.reshape(-1, 3) @ crot.T
        px = self.project(world)
        col = np.floor(px[:, 0]).astype(int)
        row = np.floor(px[:, 1]).astype(int)
        inside = (col >= 0) & (col < self.width) & (row >= 0) & (row < self.height)
        if inside.mean() < 0.9:
            raise ValueError(f"the {face} face is not in the camera's view")
        out = np.zeros((size * size, 3), dtype=np.uint8)
        out[inside] = image[row[inside], col[inside]]
        return out.reshape(size, size, 3)

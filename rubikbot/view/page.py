"""One self-contained HTML page that replays a plan: the scene's data, the viewer script and three.js,
all inline (no network, no second file). See `docs/view.md`."""

from __future__ import annotations

import html
import json
import re
from importlib import resources
from typing import Any

from rubikbot.view.scene import Scene

_SCRIPT_END = re.compile(r"</script|<!--", re.IGNORECASE)

CAMERA: dict[str, Any] = {
    "fov": 30.0,
    "target": [-0.5, -1.5, -1.2],
    "orbit": {"azimuth": 212.0, "elevation": 28.0, "distance": 24.0},
}
"""The default view: from in front of the robot's right shoulder and above, so U, F (toward the robot)
and R of the start orientation face the camera; azimuth is measured from +x toward +y, in degrees."""


ROBOT_CAMERA: dict[str, Any] = {
    "fov": 30.0,
    "target": [-18.0, 0.0, 2.0],
    "orbit": {"azimuth": -38.0, "elevation": 22.0, "distance": 150.0},
}
"""The default view when the robot is drawn: from in front of it and to its right, so the robot, both
arms and the cube show (`CAMERA` stays a choice of the page's "view" menu)."""


CUBE_BEFORE_ROBOT: dict[str, Any] = {
    "fov": 30.0,
    "target": [0.0, 0.0, 0.0],
    "orbit": {"azimuth": -35.0, "elevation": 28.0, "distance": 24.0},
}
"""The cube close-up when the robot is drawn: from in front of the robot (its arms come from behind
the cube), so the B, R and U faces of the start orientation face the camera."""


def _asset(name: str) -> str:
    return resources.files("rubikbot.view").joinpath("assets", name).read_text(encoding="utf-8")


def _raw_text(text: str) -> str:
    """Text that may sit inside a <script> element: a `</script` or `<!--` in it would end or confuse
    the element. In JSON and JavaScript strings `<\\/` means `</` and `\\u003C` means `<` (neither occurs
    in three.js or the viewer's code outside strings)."""
    return _SCRIPT_END.sub(lambda m: "<\\/" + m.group(0)[2:] if m.group(0)[1] == "/" else "\\u003C!--", text)


def page_title(scene: Scene) -> str:
    plan = scene.plan
    what = f"scramble {plan.scramble}" if plan.scramble else f"{len(plan.turns)} face turns"
    return f"rubikbot plan: {what} ({plan.planner} planner, robot {plan.robot})"


def render_page(scene: Scene, robot: dict[str, Any] | None = None) -> str:
    """The HTML text of the replay page of `scene`, with the robot's arms when `robot` is given
    (`rubikbot.view.robot.plan_robot`)."""
    data = scene.to_data()
    data["cameras"] = {"cube": CAMERA} if robot is None else {"robot": ROBOT_CAMERA, "cube": CUBE_BEFORE_ROBOT}
    data["robot"] = robot
    parts = {
        "@@TITLE@@": html.escape(page_title(scene)),
        "@@CSS@@": _asset("viewer.css"),
        "@@DATA@@": _raw_text(json.dumps(data, separators=(",", ":"))),
        "@@THREE@@": _raw_text(_asset("three.module.min.js")),
        "@@JS@@": _raw_text(_asset("viewer.js")),
    }
    page = _asset("viewer.html")
    for marker, text in parts.items():
        page = page.replace(marker, text)
    return page

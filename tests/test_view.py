"""`rubikbot view` and `plan --html`: the scene replays the plan exactly (cube model after every turn
and reorientation, grippers on their grasps), the command's errors, and the page in a real browser
(headless Chromium): no console errors, the scrambled cube at the start and the solved cube at the end,
read at known pixels of screenshots."""

from __future__ import annotations

import io
import json
import math
import os
import signal
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rubikbot.backends.pybullet.geometry import FACELET_CELLS
from rubikbot.cube import Cube, Move, format_moves, invert_moves
from rubikbot.motion import planners
from rubikbot.motion.grasps import GRASPS, Grasp
from rubikbot.motion.model import load_model
from rubikbot.motion.orientation import DIRECTIONS, ROTATIONS, parse_orientation
from rubikbot.motion.validate import validate
from rubikbot.view import plan_page, start_cube
from rubikbot.view.page import CAMERA
from rubikbot.view.scene import JAW_CLOSED, build_scene, contact_pose

from browser import Chromium, find_chromium

SCRAMBLE = "R U F2 D' L B R2 U' F D2"


@pytest.fixture(scope="module")
def model():
    m = load_model()
    m.table
    return m


def make_plan(model, scramble: str, planner: str = "fsm"):
    cube = Cube.from_scramble(scramble)
    options = {"time_budget": 1.0} if planner == "joint" else {}
    plan = planners.get(planner)(model, cube, invert_moves(scramble), pretouch=True, scramble=scramble, **options)
    validate(plan, model, cube)
    return plan


@pytest.fixture(scope="module")
def fsm_plan(model):
    return make_plan(model, SCRAMBLE)


@pytest.fixture(scope="module")
def reorienting_plan(model):
    plan = make_plan(model, SCRAMBLE, "sequential-optimal")
    assert any(a.kind == "reorient" for a in plan.actions)
    return plan


# -- the scene -------------------------------------------------------------------------------------

def closed_grasps(plan, profile, upto: int) -> dict[str, Grasp | None]:
    """The grasp each gripper is closed on after `upto` actions (None if open or away)."""
    closed = {g: (None if i is None else GRASPS[i]) for g, i in zip(("left", "right"), profile.start.grasps)}
    for a in plan.actions[:upto]:
        if a.kind == "close":
            closed[a.gripper] = Grasp.parse(a.grasp)
        elif a.kind in ("open", "transit"):
            closed[a.gripper] = None
        elif a.kind in ("turn", "reorient"):
            closed[a.gripper] = Grasp.parse(a.grasp).rolled(a.angle)
    return closed


def check_scene_replays(plan, profile):
    start = start_cube(plan)
    scene = build_scene(plan, profile, start)
    cube, orientation, key = start, profile.start.orientation, 0
    assert scene.facelets_at(0, orientation) == start.facelets
    for i, step in enumerate(scene.steps):
        a = step.action
        assert step.cube_key == key
        if a.kind == "turn":
            cube, key = cube.apply([a.move]), key + 1
            assert len(step.spin.cubies) == 9
        elif a.kind == "reorient":
            orientation, key = parse_orientation(a.orientation), key + 1
            assert len(step.spin.cubies) == 26
        else:
            assert step.spin is None
        assert scene.facelets_at(key, orientation) == cube.facelets, f"step {i}: {a}"
        for name, grasp in closed_grasps(plan, profile, i + 1).items():
            pose = scene.grippers[name][i + 1]
            if grasp is not None:  # a closed gripper sits on its grasp, jaws on the cube
                position, frame = contact_pose(grasp, pose.frame)
                assert np.allclose(pose.position, position) and np.allclose(pose.frame, frame)
                assert pose.jaw == JAW_CLOSED
    assert cube.is_solved() and key == len(scene.cube_keys) - 1
    assert scene.duration_s == pytest.approx(plan.summary.estimated_time_s)
    return scene


def test_scene_replays_the_fsm_plan(model, fsm_plan):
    check_scene_replays(fsm_plan, model.profile)


def test_scene_replays_reorientations(model, reorienting_plan):
    check_scene_replays(reorienting_plan, model.profile)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.integers(0, 17), min_size=0, max_size=14))
def test_scene_replays_any_scramble(model, moves):
    scramble = format_moves(Move.from_index(m) for m in moves)
    check_scene_replays(make_plan(model, scramble), model.profile)


def test_plan_without_a_cube_starts_from_what_its_turns_solve(model, fsm_plan):
    from dataclasses import replace

    bare = replace(fsm_plan, scramble=None, facelets=None)
    assert start_cube(bare) == Cube.from_scramble(SCRAMBLE)


def test_page_is_self_contained(model, fsm_plan):
    from html.parser import HTMLParser

    page = plan_page(fsm_plan, model.profile)
    links = []

    class Links(HTMLParser):
        def handle_starttag(self, tag, attrs):
            links.extend((tag, k, v) for k, v in attrs if k in ("src", "href", "srcset", "data") or tag == "link")

    Links().feed(page)
    assert links == [] and page.count("<script") == page.count("</script>") == 4
    data = json.loads(page.split('id="plan-data">', 1)[1].split("</script>", 1)[0])
    assert len(data["steps"]) == len(fsm_plan.actions) and len(data["cubies"]) == 26
    assert data["summary"]["turns"] == 10 and data["turns"] == list(fsm_plan.turns)


# -- the command -----------------------------------------------------------------------------------

def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "rubikbot.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory, fsm_plan):
    path = tmp_path_factory.mktemp("plans") / "plan.json"
    fsm_plan.save(path)
    return path


def test_view_writes_the_page(plan_file, tmp_path):
    out = tmp_path / "replay.html"
    r = run("view", str(plan_file), "-o", str(out), "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["output"] == str(out) and doc["bytes"] == out.stat().st_size and doc["turns"] == 10
    assert out.read_text().startswith("<!DOCTYPE html>")
    r = run("view", str(plan_file))  # default: next to the plan
    assert r.returncode == 0 and plan_file.with_suffix(".html").exists()


def test_plan_html_writes_the_same_page(plan_file, tmp_path):
    out = tmp_path / "p.html"
    r = run("plan", SCRAMBLE, "--turns", format_moves(invert_moves(SCRAMBLE)), "--table", "rules", "--html", str(out))
    assert r.returncode == 0, r.stderr
    r2 = run("view", str(plan_file), "-o", str(tmp_path / "v.html"))
    assert r2.returncode == 0
    assert out.read_text() == (tmp_path / "v.html").read_text()


@pytest.mark.parametrize("content, message", [
    ("not json", "not valid JSON"),
    ('{"planner": "fsm"}', "the plan document has no 'robot'"),
    ("[1, 2]", "a plan document must be a mapping"),
])
def test_a_file_that_is_not_a_plan_is_one_line_exit_2(tmp_path, content, message):
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    r = run("view", str(bad), "-o", str(tmp_path / "x.html"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and message in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "x.html").exists()


def test_plans_the_robot_cannot_run_are_refused(plan_file, tmp_path):
    doc = json.loads(plan_file.read_text())
    doc["robot"] = "atlas"
    other = tmp_path / "other.json"
    other.write_text(json.dumps(doc))
    r = run("view", str(other), "-o", str(tmp_path / "x.html"))
    assert r.returncode == 2 and "the plan is for robot 'atlas'" in r.stderr
    doc = json.loads(plan_file.read_text())
    doc["actions"].insert(0, {"gripper": "left", "kind": "open", "grasp": "-y/r0/d2/C", "duration_s": 0.9})
    doc.pop("summary")
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(doc))
    r = run("view", str(edited), "-o", str(tmp_path / "x.html"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "edited.json" in r.stderr, r.stderr


def test_bad_options_fail_before_work(plan_file, tmp_path):
    for args, message in [
        (["-o", str(tmp_path / "no" / "x.html")], "--output: no directory"),
        (["-o", str(plan_file)], "is the plan file itself"),
        (["--serve", "-o", "x.html"], "drop --output"),
        (["--port", "8080"], "--port is for --serve"),
    ]:
        r = run("view", str(plan_file), *args)
        assert r.returncode == 2 and message in r.stderr, (args, r.stderr)
    r = run("plan", "R U", "--compare", "--html", str(tmp_path / "x.html"))
    assert r.returncode == 2 and "--html" in r.stderr
    r = run("plan", "R U", "--html", str(tmp_path / "no" / "x.html"))
    assert r.returncode == 2 and "--html: no directory" in r.stderr


def test_serve(plan_file):
    proc = subprocess.Popen([sys.executable, "-m", "rubikbot.cli", "view", str(plan_file), "--serve"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith("serving the replay at http://127.0.0.1:"), line + proc.stderr.read()
        url = line.split()[4]
        with urllib.request.urlopen(url, timeout=30) as reply:
            page = reply.read().decode()
        assert reply.headers["Content-Type"].startswith("text/html") and 'id="plan-data"' in page
        with pytest.raises(urllib.error.HTTPError):
            urllib.request.urlopen(url + "other", timeout=30)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            code = proc.wait(timeout=30)
        except subprocess.TimeoutExpired:   # never leave the server running for the tests after
            proc.kill()
            proc.wait()
            raise
    assert code == 0


# -- the page in a real browser --------------------------------------------------------------------

WIDTH, HEIGHT = 1280, 800
STICKER_RGB = {"U": (244, 244, 240), "R": (200, 16, 46), "F": (0, 155, 72), "D": (255, 213, 0),
               "L": (255, 106, 19), "B": (0, 70, 173)}  # viewer.js STICKER
WRIST_X = -2.3  # viewer.js makeGripper: the wrist band's centre along the heading


@pytest.fixture(scope="module")
def browser():
    exe = find_chromium()
    if exe is None:
        if os.environ.get("RUBIKBOT_SKIP_BROWSER") == "1":
            pytest.skip("no chromium (RUBIKBOT_SKIP_BROWSER=1)")
        pytest.fail("the page tests need a browser: apt-get install chromium (.ci/run does), or set "
                    "RUBIKBOT_SKIP_BROWSER=1 to skip them on a machine without one")
    with Chromium(exe, WIDTH, HEIGHT) as b:
        yield b


def eye_of(camera) -> np.ndarray:
    target = np.array(camera["target"], dtype=float)
    o = camera["orbit"]
    az, el = math.radians(o["azimuth"]), math.radians(o["elevation"])
    return target + o["distance"] * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def project(point, rect, camera=CAMERA) -> tuple[int, int]:
    """Pixel of a world point under one of the page's cameras (three.js conventions, z up)."""
    target = np.array(camera["target"], dtype=float)
    o = camera["orbit"]
    az, el = math.radians(o["azimuth"]), math.radians(o["elevation"])
    eye = target + o["distance"] * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, (0, 0, 1))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    d = np.asarray(point, dtype=float) - eye
    depth = d @ forward
    half = math.tan(math.radians(camera["fov"]) / 2)
    x = (d @ right) / (depth * half * rect["width"] / rect["height"])
    y = (d @ up) / (depth * half)
    return round(rect["left"] + (x + 1) / 2 * rect["width"]), round(rect["top"] + (1 - y) / 2 * rect["height"])


def classify(rgb, palette=STICKER_RGB) -> str:
    """The palette colour nearest to a pixel, compared as chromaticity (lighting scales brightness);
    '?' for a dark pixel (the cubies' black plastic, a shadowed finger)."""
    rgb = np.asarray(rgb, dtype=float)
    if rgb.max() < 60:
        return "?"
    unit = rgb / rgb.max()
    return min(palette, key=lambda f: np.linalg.norm(unit - np.array(palette[f]) / max(palette[f])))


def expected_colours(facelets: str, orientation: int, camera=CAMERA):
    """(world face normal, cubie cell) -> colour letter shown there, for the faces the camera sees."""
    eye = eye_of(camera)
    seen = [n for n in DIRECTIONS if np.dot(n, eye) > 3]
    r = np.array(ROTATIONS[orientation], dtype=int)
    index = {(face, cell): k for k, (face, _i, cell) in enumerate(FACELET_CELLS)}
    from rubikbot.backends.pybullet.geometry import NORMALS

    by_normal = {tuple(int(v) for v in n): f for f, n in NORMALS.items()}
    out = {}
    for n in seen:
        cube_face = by_normal[tuple(int(v) for v in r.T @ np.array(n))]
        for k, (face, _i, cell) in enumerate(FACELET_CELLS):
            if face == cube_face:
                out[(n, tuple(int(v) for v in r @ np.array(cell)))] = facelets[k]
    return out


def read_stickers(png: bytes, rect, colours, camera=CAMERA) -> tuple[int, list[str]]:
    """How many visible stickers were read, and the mismatches (as text)."""
    from PIL import Image

    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)
    checked, wrong = 0, []
    for (normal, cell), letter in colours.items():
        x, y = project(np.array(cell) + 0.49 * np.array(normal), rect, camera)
        patch = image[y - 2:y + 3, x - 2:x + 3].reshape(-1, 3)
        got = classify(np.median(patch, axis=0))
        checked += 1
        if got != letter:
            wrong.append(f"{normal} {cell}: expected {letter}, read {got} at ({x}, {y}) {np.median(patch, axis=0)}")
    return checked, wrong


def glitches(errors: list[str]) -> list[str]:
    # SwiftShader reports its own readback for the screenshot as a 'GPU stall' performance note
    return [e for e in errors if "GPU stall due to ReadPixels" not in e]


def open_page(browser, path, fragment: str = "") -> dict:
    """Open a page and wait until it has drawn; the canvas's rectangle on the screen."""
    browser.open(path.as_uri() + fragment)
    browser.wait_until("document.body.dataset.ready === '1' || !document.getElementById('error').hidden")
    assert browser.evaluate("document.getElementById('error').hidden"), browser.evaluate(
        "document.getElementById('error').textContent")
    return browser.evaluate("(() => { const r = document.getElementById('scene').getBoundingClientRect();"
                            " return {left: r.left, top: r.top, width: r.width, height: r.height}; })()")


def seek(browser, fragment: str, step: int) -> None:
    browser.evaluate(f"location.hash = '{fragment}'")
    browser.wait_until(f"document.body.dataset.step === '{step}'")


@pytest.mark.parametrize("which", ["fsm", "reorienting"])
def test_page_shows_scrambled_then_solved_cube(browser, model, tmp_path, request, which):
    """With the grippers hidden every sticker the camera faces is read: 27 at the start (the scramble)
    and 27 at the end (solved, in the orientation the reorientations left it in)."""
    plan = request.getfixturevalue(f"{which}_plan")
    path = tmp_path / "replay.html"
    path.write_text(plan_page(plan, model.profile))
    rect = open_page(browser, path, "#grippers=0")
    start = start_cube(plan)
    checked, wrong = read_stickers(browser.screenshot(), rect,
                                   expected_colours(start.facelets, model.profile.start.orientation))
    assert checked == 27 and not wrong, wrong
    assert browser.evaluate("document.getElementById('step-no').textContent") == f"1 / {len(plan.actions)}"

    seek(browser, "t=end&grippers=0", len(plan.actions))
    orientation = model.profile.start.orientation
    for a in plan.actions:
        if a.kind == "reorient":
            orientation = parse_orientation(a.orientation)
    assert orientation != model.profile.start.orientation or which == "fsm"
    checked, wrong = read_stickers(browser.screenshot(), rect, expected_colours(Cube.solved().facelets, orientation))
    assert checked == 27 and not wrong, wrong
    assert browser.evaluate("document.getElementById('action').textContent") == "done: the cube is solved"
    assert glitches(browser.errors()) == []
    # nothing was fetched but the inline three.js module (a blob: URL made by the page itself)
    fetched = browser.evaluate("performance.getEntriesByType('resource').map(e => e.name)")
    assert all(url.startswith("blob:") for url in fetched), fetched


def test_page_draws_the_grippers_at_their_poses(browser, model, fsm_plan, tmp_path):
    """Each gripper is drawn where the scene puts it: at its wrist (a point outside the cube) the
    picture changes when the grippers are hidden. Both at the start (the left holding, the right at
    home), and the turner half way through the first turn; a sticker's pixel does not change."""
    from PIL import Image

    path = tmp_path / "replay.html"
    path.write_text(plan_page(fsm_plan, model.profile))
    scene = build_scene(fsm_plan, model.profile, start_cube(fsm_plan))
    rect = open_page(browser, path)
    turn = next(i for i, a in enumerate(fsm_plan.actions) if a.kind == "turn")
    turner = fsm_plan.actions[turn].gripper
    middle = (scene.steps[turn].start_s + scene.steps[turn].end_s) / 2
    spin = scene.steps[turn].spin
    half = rotation_matrix(spin.axis, spin.angle / 2)  # the page eases: half the time is half the roll

    def wrist(pose, rotation=np.eye(3)):
        return rotation @ (pose.position + pose.frame[:, 0] * WRIST_X)

    checks = [("t=0", 0, [wrist(scene.grippers[name][0]) for name in ("left", "right")]),
              (f"t={middle}", turn, [wrist(scene.grippers[turner][turn], half)])]
    untouched = np.array([-1, -1, -1]) + 0.49 * np.array([-1, 0, 0])  # a corner sticker of the face toward the robot
    for fragment, step, points in checks:
        shots = []
        for hidden in (False, True):
            seek(browser, fragment + ("&grippers=0" if hidden else ""), step)
            shots.append(np.asarray(Image.open(io.BytesIO(browser.screenshot())).convert("RGB"), dtype=int))
        changed = np.abs(shots[0] - shots[1]).max(axis=2) > 30
        for point in points:
            x, y = project(point, rect)
            assert rect["left"] <= x < rect["left"] + rect["width"] and rect["top"] <= y < rect["top"] + rect["height"]
            assert changed[y - 1:y + 2, x - 1:x + 2].all(), (fragment, point)
        x, y = project(untouched, rect)
        assert not changed[y, x]
    assert glitches(browser.errors()) == []


def rotation_matrix(axis, degrees: float) -> np.ndarray:
    from rubikbot.backends.pybullet.geometry import axis_angle

    return axis_angle(np.array(axis, dtype=float), math.radians(degrees))


def test_page_controls(browser, model, fsm_plan, tmp_path):
    path = tmp_path / "replay.html"
    path.write_text(plan_page(fsm_plan, model.profile))
    browser.open(path.as_uri() + "#step=3")
    browser.wait_until("document.body.dataset.ready === '1'")
    t3 = fsm_plan.actions[0].duration_s + fsm_plan.actions[1].duration_s
    assert browser.evaluate("window.rubikbotView.time") == pytest.approx(t3, abs=1e-6)
    browser.evaluate("document.getElementById('fwd').click()")
    assert browser.evaluate("document.body.dataset.step") == "3"
    assert browser.evaluate("document.querySelectorAll('.lane div.now').length") == 1
    browser.evaluate("document.getElementById('back').click(); document.getElementById('back').click()")
    assert browser.evaluate("document.body.dataset.step") == "1"
    browser.evaluate("document.getElementById('speed').value = '20'; document.getElementById('play').click()")
    browser.evaluate("new Promise(r => setTimeout(r, 500))")
    browser.evaluate("document.getElementById('play').click()")  # pause
    played = browser.evaluate("window.rubikbotView.time")
    assert played > fsm_plan.actions[0].duration_s + 2  # 0.5 s at 20x is 10 s of plan time
    browser.evaluate("new Promise(r => setTimeout(r, 300))")
    assert browser.evaluate("window.rubikbotView.time") == played  # paused
    browser.evaluate("const s = document.getElementById('scrub'); s.value = 500;"
                     " s.dispatchEvent(new Event('input'))")
    assert browser.evaluate("window.rubikbotView.time") == pytest.approx(fsm_plan.summary.estimated_time_s / 2)
    text = browser.evaluate("document.getElementById('action').textContent")
    assert text.startswith(("left ", "right "))
    assert glitches(browser.errors()) == []


def test_page_of_an_empty_plan(browser, model, tmp_path):
    """A solved cube's plan has no step: the page still draws, at its end, without an error."""
    plan = make_plan(model, "")
    assert plan.actions == ()
    path = tmp_path / "empty.html"
    path.write_text(plan_page(plan, model.profile))
    rect = open_page(browser, path, "#grippers=0")
    assert browser.evaluate("document.getElementById('step-no').textContent") == "end / 0"
    checked, wrong = read_stickers(browser.screenshot(), rect,
                                   expected_colours(Cube.solved().facelets, model.profile.start.orientation))
    assert checked == 27 and not wrong, wrong
    browser.evaluate("document.getElementById('play').click(); document.getElementById('fwd').click()")
    assert glitches(browser.errors()) == []


# -- the robot's arms ------------------------------------------------------------------------------

PANDA = "franka_panda/panda.urdf"


def pybullet_links(path: str, values: dict[str, float]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every link's world pose by pybullet's forward kinematics (fixed base at the origin)."""
    import pybullet as p

    from rubikbot.backends.pybullet.geometry import matrix_from_quat
    from rubikbot.backends.pybullet.world import quiet_stdout

    with quiet_stdout((1, 2)):
        cid = p.connect(p.DIRECT)
        body = p.loadURDF(path, useFixedBase=True, physicsClientId=cid)
    try:
        out = {}
        for i in range(p.getNumJoints(body, physicsClientId=cid)):
            info = p.getJointInfo(body, i, physicsClientId=cid)
            p.resetJointState(body, i, values.get(info[1].decode(), 0.0), physicsClientId=cid)
        for i in range(p.getNumJoints(body, physicsClientId=cid)):
            state = p.getLinkState(body, i, computeForwardKinematics=True, physicsClientId=cid)
            out[p.getJointInfo(body, i, physicsClientId=cid)[12].decode()] = (np.array(state[4]),
                                                                               matrix_from_quat(state[5]))
        return out
    finally:
        p.disconnect(cid)


@pytest.mark.parametrize("model_file", [PANDA, "kuka_iiwa/model.urdf"])
def test_forward_kinematics_matches_pybullet(model_file):
    import pybullet_data

    from rubikbot.view.robot import forward_kinematics, read_urdf

    path = str(Path(pybullet_data.getDataPath()) / model_file)
    urdf = read_urdf(path)
    moving = [j for j in urdf.joints if j.kind in ("revolute", "continuous", "prismatic")]
    rng = np.random.default_rng(1)
    for _ in range(5):
        values = {j.name: float(rng.uniform(-2, 2) if j.kind != "prismatic" else rng.uniform(0, 0.04))
                  for j in moving}
        ours = forward_kinematics(urdf, values)
        for link, (position, rotation) in pybullet_links(path, values).items():
            assert np.allclose(ours[link][0], position, atol=1e-6), link
            assert np.allclose(ours[link][1], rotation, atol=1e-6), link


def test_packed_meshes_keep_their_triangles():
    import base64

    import pybullet_data

    from rubikbot.view.robot import pack_mesh, read_mesh

    triangles = read_mesh(Path(pybullet_data.getDataPath()) / "franka_panda/meshes/visual/link1.obj")
    packed = pack_mesh(triangles)
    vertices = np.frombuffer(base64.b64decode(packed["vertices"]), "<u2").reshape(-1, 3)
    index = np.frombuffer(base64.b64decode(packed["indices"]), "<u4" if packed["wide"] else "<u2")
    back = (np.array(packed["min"]) + vertices / 65535 * np.array(packed["span"]))[index].reshape(-1, 3, 3)
    assert back.shape == triangles.shape
    assert np.abs(back - triangles).max() <= max(packed["span"]) / 65535


def test_page_moves_the_arms_along_their_trajectories(browser, model, fsm_plan, tmp_path):
    """The page's forward kinematics of URDF arms (two Pandas from pybullet_data, one turned and moved,
    as in a profile whose arms have URDFs of their own) at plan time t is pybullet's at the trajectory's
    configuration interpolated at t, placed in the scene; an arm holds its pose between trajectories."""
    import pybullet_data

    from rubikbot.backends.pybullet.geometry import axis_angle
    from rubikbot.view.page import render_page
    from rubikbot.view.robot import Body, read_urdf, robot_data

    path = str(Path(pybullet_data.getDataPath()) / PANDA)
    urdf = read_urdf(path)
    joints = [f"panda_joint{k}" for k in range(1, 8)]
    q0, q1 = [0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8], [0.9, 0.3, -0.5, -1.2, 0.6, 2.2, -0.4]
    tracks = {"left": {"joints": joints, "start": q0,
                       "segments": [{"t0": 1.0, "times": [0.0, 2.0, 4.0], "positions": [q0, q1, q0]}]},
              "right": {"joints": joints, "start": q1, "segments": []}}
    fingers = {"fingers": ["panda_finger_joint1", "panda_finger_joint2"], "open": 0.04, "closed": 0.01}
    arms = {"left": {"body": 0, **fingers}, "right": {"body": 1, **fingers}}
    scale = 20.0
    placements = [(np.eye(3), np.array([-10.0, 2.0, -8.0])),
                  (axis_angle(np.array([0.0, 0.0, 1.0]), math.pi / 2), np.array([5.0, -9.0, -8.0]))]
    robot = robot_data([Body(urdf, {}, r, t, scale) for r, t in placements], arms, tracks)
    page = tmp_path / "robot.html"
    page.write_text(render_page(build_scene(fsm_plan, model.profile, start_cube(fsm_plan)), robot))
    open_page(browser, page)
    for t, q in [(0.5, q0), (2.0, np.add(q0, q1) / 2), (3.0, q1), (4.0, np.add(q0, q1) / 2), (9.0, q0)]:
        browser.evaluate(f"window.rubikbotView.seek({t})")
        for body, config in ((0, q), (1, q1)):
            expected = pybullet_links(path, dict(zip(joints, map(float, config))))
            rotation, translation = placements[body]
            for link in ("panda_link4", "panda_hand"):
                got = browser.evaluate(f"window.rubikbotView.linkPosition('{link}', {body})")
                assert np.allclose(got, translation + scale * rotation @ expected[link][0], atol=1e-3), (t, body, link)
    assert browser.evaluate("document.getElementById('view').options.length") == 2
    assert glitches(browser.errors()) == []


def test_pr2_page_places_the_robot_from_its_profile(browser, model, fsm_plan, tmp_path):
    """The shipped PR2 (URDF, meshes, torso height, cube pose of the profile's kinematics section) on
    a plan whose arm actions carry trajectories: the page draws the robot instead of the grippers, and
    its tool frames are where pybullet puts them, in cubie pitches about the cube's centre."""
    from dataclasses import replace

    from rubikbot.motion.plan import ARM_TRAJECTORY_KINDS, Trajectory

    kin = model.profile.kinematics
    arms = {a.name: a for a in kin.arms}
    bent = {}
    actions = []
    for a in fsm_plan.actions:
        if a.kind in ARM_TRAJECTORY_KINDS:
            home = list(arms[a.gripper].home)
            bent[a.gripper] = q = [v + (0.4 if k in (0, 3) else 0.0) for k, v in enumerate(home)]
            a = replace(a, trajectory=Trajectory(a.gripper, arms[a.gripper].joints,
                                                 (0.0, a.duration_s / 2, a.duration_s), (home, q, home)))
        actions.append(a)
    plan = replace(fsm_plan, actions=tuple(actions))
    path = tmp_path / "pr2.html"
    path.write_text(plan_page(plan, model.profile))
    rect = open_page(browser, path)
    assert browser.evaluate("document.getElementById('view').value") == "robot"
    first = next(i for i, a in enumerate(plan.actions) if a.trajectory is not None)
    mover = plan.actions[first].gripper
    t = sum(a.duration_s for a in plan.actions[:first]) + plan.actions[first].duration_s / 2
    browser.evaluate(f"window.rubikbotView.seek({t})")
    values = {**kin.fixed_joints, **dict(zip(arms[mover].joints, bent[mover]))}
    other = "left" if mover == "right" else "right"
    values.update(zip(arms[other].joints, arms[other].home))
    expected = pybullet_links(str(kin.urdf), values)
    pitch = kin.cube_edge_m / 3
    for arm in arms.values():
        got = browser.evaluate(f"window.rubikbotView.linkPosition('{arm.tool_link}')")
        want = (expected[arm.tool_link][0] - np.array(kin.cube.position)) / pitch
        assert np.allclose(got, want, atol=1e-3), (arm.name, got, want)
    # the cube close-up, robot hidden: the stickers are the cube's, as without the robot
    from rubikbot.view.page import CUBE_BEFORE_ROBOT

    seek(browser, "t=0&view=cube&grippers=0", 0)
    checked, wrong = read_stickers(browser.screenshot(), rect,
                                   expected_colours(start_cube(plan).facelets, model.profile.start.orientation,
                                                    CUBE_BEFORE_ROBOT), CUBE_BEFORE_ROBOT)
    assert checked == 27 and not wrong, wrong
    assert glitches(browser.errors()) == []

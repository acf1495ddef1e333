"""The pybullet world: connection (DIRECT or GUI), physics parameters, the table, stepping and time."""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager
from dataclasses import dataclass


class BackendUnavailable(RuntimeError):
    """The simulator cannot start here (no display for the GUI, pybullet missing)."""


@dataclass(frozen=True)
class PhysicsSettings:
    """Numerical settings of the simulation; the defaults are tuned for speed with stable grasps."""

    time_step: float = 1.0 / 240.0
    solver_iterations: int = 30
    gravity: float = -9.81


def _flush_c_stdout() -> None:
    """Flush the C library's stdio buffers (pybullet prints with printf; a pipe buffers it)."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # pragma: no cover - no C library to flush here
        pass


@contextmanager
def quiet_stdout(fds: tuple[int, ...] = (1,)):
    """Send file descriptor 1 (and any other of `fds`) to /dev/null for the duration: pybullet's own
    `argv[0]=` and `pybullet build time` lines are written by C code, below Python's sys.stdout, and
    the process's stdout must stay what the CLI prints (one clean JSON document with --json)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, ValueError):  # pragma: no cover - stream closed or replaced
            pass
    _flush_c_stdout()
    saved: list[tuple[int, int]] = []
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in fds:
            try:
                saved.append((fd, os.dup(fd)))
            except OSError:  # pragma: no cover - fd not open: nothing to protect
                continue
            os.dup2(devnull, fd)
        yield
    finally:
        _flush_c_stdout()
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


def display_problem() -> str | None:
    """Why a GUI window cannot open here (None when it can): no DISPLAY / WAYLAND_DISPLAY, or one that
    names a server nobody answers on. Checked before pybullet tries, because pybullet's GUI prints
    "cannot connect to X server" and ends the whole process."""
    if sys.platform.startswith(("win", "darwin")):
        return None
    display = os.environ.get("DISPLAY")
    wayland = os.environ.get("WAYLAND_DISPLAY")
    if not display and not wayland:
        return ("--gui needs a display (no DISPLAY or WAYLAND_DISPLAY is set); run without --gui for the "
                "headless DIRECT mode")
    if display and _x_server_answers(display):
        return None
    if wayland and not display:
        return (f"--gui: pybullet's window needs an X server (XWayland); WAYLAND_DISPLAY={wayland} is set "
                "but DISPLAY is not")
    return (f"--gui: no X server answers on DISPLAY={display}; start one (or unset DISPLAY) or run "
            "without --gui for the headless DIRECT mode")


def _x_server_answers(display: str) -> bool:
    """Whether an X server accepts a connection on `display` (libX11's XOpenDisplay when the library
    is present, else a socket connection to the display's Unix or TCP address)."""
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("X11")
    if name:
        try:
            x11 = ctypes.CDLL(name)
            x11.XOpenDisplay.restype = ctypes.c_void_p
            x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
            handle = x11.XOpenDisplay(display.encode())
            if handle:
                x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
                x11.XCloseDisplay(handle)
                return True
            return False
        except (OSError, AttributeError):
            pass
    import re
    import socket

    m = re.fullmatch(r"(?:unix)?([^:]*):(\d+)(?:\.\d+)?", display)
    if not m:
        return False
    host, number = m.group(1), int(m.group(2))
    try:
        if host in ("", "unix"):
            with socket.socket(socket.AF_UNIX) as s:
                s.settimeout(1.0)
                s.connect(f"/tmp/.X11-unix/X{number}")
        else:
            with socket.create_connection((host, 6000 + number), timeout=1.0):
                pass
    except OSError:
        return False
    return True


class World:
    """One pybullet physics client with its clock; every body is created through `self.p`."""

    def __init__(self, gui: bool = False, settings: PhysicsSettings | None = None) -> None:
        try:
            with quiet_stdout((1, 2)):  # the import's banner goes to stderr in some builds
                import pybullet
                from pybullet_utils import bullet_client
        except ImportError as exc:  # pragma: no cover - pybullet is a dependency
            raise BackendUnavailable(f"pybullet is not installed ({exc}); pip install pybullet") from exc
        problem = display_problem() if gui else None
        if problem:
            raise BackendUnavailable(problem)
        self.settings = settings or PhysicsSettings()
        self.gui = gui
        self.pb = pybullet
        mode = pybullet.GUI if gui else pybullet.DIRECT
        try:
            with quiet_stdout():
                self.p = bullet_client.BulletClient(connection_mode=mode)
        except Exception as exc:  # pragma: no cover - depends on the machine's OpenGL
            raise BackendUnavailable(f"cannot open the pybullet {'GUI' if gui else 'DIRECT'} client: {exc}")
        if gui and not self.p.isConnected():  # pragma: no cover
            raise BackendUnavailable("cannot open the pybullet GUI window")
        s = self.settings
        self.p.setGravity(0, 0, s.gravity)
        self.p.setPhysicsEngineParameter(fixedTimeStep=s.time_step, numSolverIterations=s.solver_iterations,
                                         numSubSteps=0, deterministicOverlappingPairs=1)
        if gui:  # pragma: no cover - needs a display
            self.p.configureDebugVisualizer(self.p.COV_ENABLE_GUI, 0)
            self.p.resetDebugVisualizerCamera(0.45, 200, -25, [0.0, 0.0, 1.0])
        self.steps = 0
        self.sim_time = 0.0  # simulated seconds, physics steps plus kinematic (counted) time
        self._closed = False
        self.table = None
        self.before_step: list = []
        """Callables run before every physics step (e.g. the arms' counterbalance)."""

    def add_table(self, top_z: float, centre=(0.0, 0.0), half_size=(0.4, 0.6)) -> int:
        """A static table top below the workspace (what a dropped cube falls onto)."""
        p = self.p
        half = [half_size[0], half_size[1], 0.02]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.55, 0.42, 0.3, 1])
        self.table = p.createMultiBody(0, col, vis, [float(centre[0]), float(centre[1]), top_z - half[2]])
        from rubikbot.backends.pybullet.cube import GROUP_CUBE, GROUP_WORLD

        p.setCollisionFilterGroupMask(self.table, -1, GROUP_WORLD, GROUP_WORLD | GROUP_CUBE)
        return self.table

    def step(self, n: int = 1, hook=None) -> None:
        """Step the physics n times; `hook()` is called before each step (to drive constraints)."""
        p = self.p
        dt = self.settings.time_step
        before = self.before_step
        for _ in range(n):
            for fn in before:
                fn()
            if hook is not None:
                hook()
            p.stepSimulation()
            self.steps += 1
            self.sim_time += dt

    def advance_clock(self, seconds: float) -> None:
        """Count time that is interpolated kinematically rather than stepped."""
        self.sim_time += max(0.0, seconds)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            try:
                self.p.disconnect()
            except Exception:  # pragma: no cover - already gone
                pass

    def __enter__(self) -> "World":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

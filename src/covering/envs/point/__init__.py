"""HIRO's point tasks on MuJoCo: PointMaze, PointPush and PointFall (`env.PointEnv`).

MuJoCo picks its OpenGL backend when it is first imported. On a Linux machine with no screen
and no choice made (`MUJOCO_GL` unset), one that can render offscreen is chosen here, before
`env` imports mujoco: EGL where its library is installed, else OSMesa where that one is; with
neither, images are drawn from the state (`render.make_renderer`).
"""

import ctypes.util
import os
import sys


def offscreen_backend(platform: str, display: str | None, find_library) -> str | None:
    """The `MUJOCO_GL` to set on a machine with no screen: "egl" or "osmesa", whichever library
    `find_library` finds first, or None (leave MuJoCo's choice, or a machine with a screen)."""
    if not platform.startswith("linux") or display:
        return None
    for backend, library in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if find_library(library):
            return backend
    return None


_backend = offscreen_backend(sys.platform, os.environ.get("DISPLAY"), ctypes.util.find_library)
if _backend is not None:
    os.environ.setdefault("MUJOCO_GL", _backend)

"""HIRO's point tasks on MuJoCo: PointMaze, PointPush and PointFall (`env.PointEnv`).

MuJoCo picks its OpenGL backend when it is first imported. On a Linux machine with no screen
and no choice made (`MUJOCO_GL` unset), EGL is the one that can render offscreen, so it is
chosen here, before `env` imports mujoco; where it fails, images are drawn from the state
(`render.make_renderer`).
"""

import os
import sys

if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

"""Top-down images of a point task, on a machine with or without a screen.

`make_renderer(env, "auto")` takes MuJoCo's own renderer from the top camera where an OpenGL
context can be made (EGL on a headless Linux machine, see `covering.envs.point`), and otherwise
draws the state with numpy: cells, chasm, block, goal and the robot with its heading. "mujoco"
and "state" ask for one of them.
"""

from __future__ import annotations

import warnings

import numpy as np

COLOURS = {"wall": (102, 102, 102), "free": (204, 230, 204), "chasm": (40, 30, 20),
           "platform": (190, 190, 160), "block": (51, 102, 204), "goal": (230, 50, 50),
           "robot": (204, 153, 102), "arrow": (80, 50, 25)}


def make_renderer(env, kind: str = "auto", size: int = 256):
    """A callable env -> (size, size, 3) uint8 image."""
    if kind not in ("auto", "mujoco", "state"):
        raise ValueError(f"renderer must be auto, mujoco or state, got {kind!r}")
    if kind != "state":
        try:
            return MujocoCamera(env, size)
        except Exception as err:   # no OpenGL context on this machine
            if kind == "mujoco":
                raise RuntimeError(f"MuJoCo's renderer needs an OpenGL context ({err}); set "
                                   "MUJOCO_GL=egl or osmesa, or use renderer='state'") from None
            warnings.warn(f"MuJoCo's renderer is not available ({type(err).__name__}); "
                          "drawing the state with numpy instead", stacklevel=3)
    return StateDrawing(size)


class MujocoCamera:
    """MuJoCo's renderer looking down from the model's top camera."""

    def __init__(self, env, size: int):
        import mujoco
        self._mujoco = mujoco
        self.renderer = mujoco.Renderer(env.model, size, size)
        self.renderer.update_scene(env.data, camera="top")
        self.renderer.render()   # fails here, not later, where there is no context

    def __call__(self, env) -> np.ndarray:
        self.renderer.update_scene(env.data, camera="top")
        return self.renderer.render().copy()

    def close(self) -> None:
        self.renderer.close()


class StateDrawing:
    """The state drawn from above with numpy: one pixel row per 1/scale of world y, +y up."""

    def __init__(self, size: int):
        self.size = size

    def __call__(self, env) -> np.ndarray:
        layout = env.layout
        n_rows, n_cols = layout.shape
        s = layout.cell_size
        x0, y0 = layout.centre(0, 0)
        left, bottom = x0 - s / 2, y0 - s / 2
        scale = self.size / (max(n_rows, n_cols) * s)
        image = np.zeros((self.size, self.size, 3), dtype=np.uint8)
        ys, xs = np.mgrid[0:self.size, 0:self.size]
        world_x = left + (xs + 0.5) / scale
        world_y = bottom + (self.size - ys - 0.5) / scale    # row 0 of the image is the top
        cell = layout.cell_of(np.stack([world_x.ravel(), world_y.ravel()], axis=1))
        inside = ((cell[:, 0] >= 0) & (cell[:, 0] < n_rows) & (cell[:, 1] >= 0)
                  & (cell[:, 1] < n_cols))
        chars = np.full(cell.shape[0], "1")
        chars[inside] = [layout.rows[i][j] for i, j in cell[inside]]
        floor = "platform" if layout.elevated else "free"
        for char, name in (("1", "wall"), ("C", "chasm"), ("0", floor), ("r", floor),
                           ("B", floor)):
            image.reshape(-1, 3)[chars == char] = COLOURS[name]

        def disc(cx, cy, radius, colour):
            image[(world_x - cx) ** 2 + (world_y - cy) ** 2 <= radius ** 2] = colour

        disc(*layout.goal, 0.5, COLOURS["goal"])
        block = env.block_position
        if block is not None:
            half = 0.495 * s
            image[(np.abs(world_x - block[0]) <= half) & (np.abs(world_y - block[1]) <= half)] = \
                COLOURS["block"]
        x, y = env.xy
        heading = float(env.data.qpos[env._heading])
        disc(x, y, 0.5, COLOURS["robot"])
        for t in np.linspace(0.0, 0.9, 10):
            disc(x + t * np.cos(heading), y + t * np.sin(heading), 0.12, COLOURS["arrow"])
        return image

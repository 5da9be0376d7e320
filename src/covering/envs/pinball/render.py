"""Frames of Pinball (Konidaris & Barto 2009) drawn the way the paper draws the domain.

specs/pinball.md, "Drawing": y up (the classic renderers draw y down), obstacles filled black
(the overlapping wall rectangles form a frame), the start a purple disc, the goal a red cross.
The ball is a blue disc. Frames are rasterised with numpy, so `rgb_array` needs no display and
no matplotlib; `human` shows the same frames in a matplotlib window. Without a display (a
headless machine, CI) `human` warns once and draws nothing instead of failing inside a GUI
toolkit, so `check_env`, which opens every declared render mode, still passes there.
"""

from __future__ import annotations

import os
import sys

import numpy as np
from gymnasium import logger

from covering.envs.pinball.config import PinballConfig

WHITE = (255, 255, 255)
BLACK = (0, 0, 0)
PURPLE = (128, 0, 128)
RED = (220, 20, 20)
BLUE = (30, 60, 230)
NON_INTERACTIVE_BACKENDS = frozenset({"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"})


def pixel_centres(size: int) -> np.ndarray:
    """(size * size, 2) (x, y) of every pixel centre, row 0 at the top (y = 1): y up."""
    coords = (np.arange(size) + 0.5) / size
    xs, ys = np.meshgrid(coords, coords[::-1])
    return np.stack([xs.ravel(), ys.ravel()], axis=1)


def _paint_disc(image: np.ndarray, x: float, y: float, radius: float, colour) -> None:
    size = image.shape[0]
    r_px = max(radius * size, 1.0)
    col, row = x * size, (1.0 - y) * size
    r0, r1 = max(int(row - r_px - 1), 0), min(int(row + r_px + 2), size)
    c0, c1 = max(int(col - r_px - 1), 0), min(int(col + r_px + 2), size)
    if r0 >= r1 or c0 >= c1:
        return
    rr, cc = np.mgrid[r0:r1, c0:c1]
    inside = (rr + 0.5 - row) ** 2 + (cc + 0.5 - col) ** 2 <= r_px ** 2
    image[rr[inside], cc[inside]] = colour


def _paint_cross(image: np.ndarray, x: float, y: float, half: float, colour) -> None:
    size = image.shape[0]
    width = max(1.5, size / 200)
    h_px = max(half * size, 3.0)
    col, row = x * size, (1.0 - y) * size
    r0, r1 = max(int(row - h_px - 1), 0), min(int(row + h_px + 2), size)
    c0, c1 = max(int(col - h_px - 1), 0), min(int(col + h_px + 2), size)
    if r0 >= r1 or c0 >= c1:
        return
    rr, cc = np.mgrid[r0:r1, c0:c1]
    dr, dc = rr + 0.5 - row, cc + 0.5 - col
    on = ((np.abs(dr - dc) <= width) | (np.abs(dr + dc) <= width)) \
        & (np.abs(dr) <= h_px) & (np.abs(dc) <= h_px)
    image[rr[on], cc[on]] = colour


def draw_background(config: PinballConfig, size: int = 400) -> np.ndarray:
    """(size, size, 3) uint8: white arena, black obstacles, purple start, red goal cross."""
    image = np.full((size, size, 3), WHITE, dtype=np.uint8)
    blocked = config.inside_obstacle(pixel_centres(size)).reshape(size, size)
    image[blocked] = BLACK
    x, y = config.starts[0]
    _paint_disc(image, x, y, config.ball_radius, PURPLE)
    tx, ty, tr = config.target
    _paint_cross(image, tx, ty, tr * 0.75, RED)
    return image


def display_available() -> bool:
    """Whether a matplotlib window can open: a display, and a backend that is not file-only."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        return False
    return os.environ.get("MPLBACKEND", "").lower() not in NON_INTERACTIVE_BACKENDS


class PinballRenderer:
    """Draws states of one configuration; holds the static background and the human window."""

    def __init__(self, config: PinballConfig, size: int = 400, mode: str = "rgb_array",
                 fps: int = 20):
        self.config = config
        self.size = int(size)
        self.mode = mode
        self.fps = fps
        self.background = draw_background(config, self.size)
        self._figure = None
        self._image = None
        self.headless = False
        if mode == "human" and not display_available():
            self._fall_back("no display (DISPLAY and WAYLAND_DISPLAY are unset, or MPLBACKEND "
                            "is non-interactive)")

    def _fall_back(self, why: str) -> None:
        logger.warn(f"render_mode='human' has {why}: nothing will be drawn; use "
                    "render_mode='rgb_array' and save the frames")
        self.headless = True

    def frame(self, state) -> np.ndarray:
        image = self.background.copy()
        _paint_disc(image, float(state[0]), float(state[1]), self.config.ball_radius, BLUE)
        return image

    def show(self, state) -> None:
        if self.headless:
            return
        import matplotlib.pyplot as plt

        frame = self.frame(state)
        if self._figure is None or not plt.fignum_exists(self._figure.number):
            if plt.get_backend().lower() in NON_INTERACTIVE_BACKENDS:
                self._fall_back(f"the non-interactive matplotlib backend "
                                f"{plt.get_backend()!r}")
                return
            self._figure, ax = plt.subplots(figsize=(5, 5))
            self._image = ax.imshow(frame, extent=(0, 1, 0, 1))
            ax.set_axis_off()
            ax.set_title(self.config.name)
            plt.show(block=False)
        else:
            self._image.set_data(frame)
        self._figure.canvas.draw_idle()
        plt.pause(1.0 / self.fps)

    def close(self) -> None:
        if self._figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self._figure)
            self._figure = None
            self._image = None

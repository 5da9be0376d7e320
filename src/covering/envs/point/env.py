"""PointMaze, PointPush and PointFall as Gymnasium environments on the official `mujoco` bindings.

    import gymnasium as gym, covering
    env = gym.make("covering/PointFall-v0", observe_block=True)

- Action (a0, a1) in [-1, 1] x [-0.25, 0.25], HIRO's: turn by a1, then move 0.2 a0 along the
  heading. Here that is a velocity command to MuJoCo's actuators (0.2 a0 per 0.02 s step along
  the new heading, a1 per step of turn), so contacts, not code, decide where the robot goes.
- Observation (x, y, heading, vx, vy, vheading, 0.001 t), HIRO's 7 numbers, the heading in
  [-pi, pi); with `observe_block=True` (PointPush and PointFall) the block's (x, y, z) follow.
- Reward 8000 on reaching the goal (within `GOAL_RADIUS`), which ends the episode
  (terminated); otherwise -(distance to the goal) / (the largest distance in the maze). HIRO
  never ends an episode; here the goal does, so a return counts one arrival. Time limits are
  the registration's (2000 steps, the paper's offline episodes) or the experiment's.
- Start: the origin, with a heading drawn uniformly from [-pi, pi) (the paper);
  `reset(options={"xy": (x, y)})` starts elsewhere in free space (uniform-start sampling).
- info: `xy`, `fell` (PointFall: the robot is below the platforms, in the chasm, and can never
  leave it) and `goal_reached`.
"""

from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from covering.envs.point.layouts import GOAL_RADIUS, LAYOUTS
from covering.envs.point.model import FRAME_SKIP, ROBOT_RADIUS, TIMESTEP, model_xml

GOAL_REWARD = 8000.0
MOVE_SCALE = 0.2
"""HIRO: the robot moves 0.2 a0 along its heading per step."""
OBS_SIZE = 7
ACTION_LOW = np.array([-1.0, -0.25])
ACTION_HIGH = np.array([1.0, 0.25])
"""HIRO's action space: (move, turn)."""
TWO_PI = 2 * math.pi


def point_env_name(task: str, observe_block: bool = False) -> str:
    """The name saved options and cache entries carry: the task, and whether its observation
    holds the block (which changes its shape)."""
    return f"Point{task.capitalize()}" + ("+block" if observe_block else "")


class PointEnv(gym.Env):
    """One of HIRO's point tasks: `task` is "maze", "push" or "fall"."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, task: str = "maze", observe_block: bool = False,
                 render_mode: str | None = None, render_size: int = 256,
                 renderer: str = "auto"):
        if task not in LAYOUTS:
            raise ValueError(f"unknown point task {task!r}: use one of {', '.join(LAYOUTS)}")
        self.layout = LAYOUTS[task]
        if observe_block and not self.layout.block_axes:
            raise ValueError(f"observe_block=True, but Point{task.capitalize()} has no block: "
                             "leave it False")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.task, self.observe_block, self.render_mode = task, observe_block, render_mode
        self._build_simulation()
        self.dt = self.model.opt.timestep * FRAME_SKIP
        self._goal = self.layout.goal
        self._scale = self.layout.max_goal_distance
        self._fall_z = self.layout.platform_height   # robot centre below it: in the chasm
        self.action_space = spaces.Box(ACTION_LOW.astype(np.float32),
                                       ACTION_HIGH.astype(np.float32), dtype=np.float32)
        size = OBS_SIZE + (3 if observe_block else 0)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64)
        self._render_size, self._renderer_kind, self._renderer = render_size, renderer, None
        self._t = 0

    def _build_simulation(self) -> None:
        self.model = mujoco.MjModel.from_xml_string(model_xml(self.layout))
        self.data = mujoco.MjData(self.model)
        joints = [self.model.joint(name) for name in ("slide_x", "slide_y", "rot")]
        self._qpos_index = tuple(int(j.qposadr[0]) for j in joints)   # x, y, heading
        self._qvel_index = tuple(int(j.dofadr[0]) for j in joints)
        self._heading = self._qpos_index[2]
        self._robot = self.model.body("robot").id
        self._block = self.model.body("block").id if self.layout.block_axes else None

    # --- state ---------------------------------------------------------------------------

    @property
    def xy(self) -> np.ndarray:
        return self.data.xpos[self._robot, :2].copy()

    @property
    def block_position(self) -> np.ndarray | None:
        return None if self._block is None else self.data.xpos[self._block].copy()

    @property
    def fell(self) -> bool:
        return self.layout.elevated and self.data.xpos[self._robot, 2] < self._fall_z

    def _obs(self) -> np.ndarray:
        qpos, qvel = self.data.qpos, self.data.qvel
        (x, y, heading), (vx, vy, vheading) = self._qpos_index, self._qvel_index
        robot = (qpos[x], qpos[y], (qpos[heading] + math.pi) % TWO_PI - math.pi,
                 qvel[vx], qvel[vy], qvel[vheading], 0.001 * self._t)
        if self.observe_block:
            return np.concatenate([robot, self.data.xpos[self._block]])
        return np.array(robot)

    def _info(self, reached: bool) -> dict:
        return {"xy": self.xy, "fell": bool(self.fell), "goal_reached": bool(reached)}

    # --- gymnasium -----------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._heading] = self.np_random.uniform(-math.pi, math.pi)
        if options and "xy" in options:   # a start other than the layout's (uniform starts)
            x, y = self._checked_start(options["xy"])
            self.data.qpos[self._qpos_index[0]], self.data.qpos[self._qpos_index[1]] = x, y
        mujoco.mj_forward(self.model, self.data)
        self._t = 0
        return self._obs(), self._info(False)

    def step(self, action):
        move, turn = self._checked(action)
        data = self.data
        heading = data.qpos[self._heading] + turn
        speed = MOVE_SCALE * move / self.dt
        data.ctrl[:] = (speed * math.cos(heading), speed * math.sin(heading), turn / self.dt)
        mujoco.mj_step(self.model, data, nstep=FRAME_SKIP)
        self._t += 1
        x, y, z = data.xpos[self._robot].tolist()
        distance = math.hypot(x - self._goal[0], y - self._goal[1])
        fell = self.layout.elevated and z < self._fall_z
        reached = distance <= GOAL_RADIUS and not fell
        reward = GOAL_REWARD if reached else -distance / self._scale
        info = {"xy": np.array((x, y)), "fell": fell, "goal_reached": reached}
        return self._obs(), reward, reached, False, info

    def _checked_start(self, xy) -> tuple[float, float]:
        xy = np.asarray(xy, dtype=np.float64)
        if xy.shape != (2,) or not np.isfinite(xy).all():
            raise ValueError(f"reset option xy must be 2 finite numbers, got {xy.tolist()}")
        if self.layout.clearance(xy)[0] < ROBOT_RADIUS:
            raise ValueError(f"start {xy.tolist()} is not free: the robot (radius "
                             f"{ROBOT_RADIUS}) would overlap a wall, the chasm or the block; "
                             "pick a point in a free cell")
        return float(xy[0]), float(xy[1])

    def _checked(self, action) -> tuple[float, float]:
        """(move, turn) from an action, refused in one line when it is outside the space."""
        action = np.asarray(action)
        if action.shape != (2,) or action.dtype.kind not in "fiu":
            raise ValueError(f"action must be 2 numbers (move, turn), shape (2,); got shape "
                             f"{action.shape} of {action.dtype}")
        move, turn = action.tolist()
        if not (-1.0 <= move <= 1.0 and -0.25 <= turn <= 0.25):   # NaN fails here too
            raise ValueError(f"action {action.tolist()} is not in the action space "
                             "[-1, 1] x [-0.25, 0.25]: clip it to the space")
        return move, turn

    @property
    def options_name(self) -> str:
        """The environment name options saved for this task carry (`covering.saved_options`)."""
        return point_env_name(self.task, self.observe_block)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from covering.envs.point.render import make_renderer
        if self._renderer is None:
            self._renderer = make_renderer(self, self._renderer_kind, self._render_size)
        return self._renderer(self)

    def close(self):
        if self._renderer is not None and hasattr(self._renderer, "close"):
            self._renderer.close()
        self._renderer = None

    # --- pickling (the MuJoCo objects are rebuilt, then given the whole integration state) --

    def __getstate__(self):
        state = {k: v for k, v in self.__dict__.items()
                 if k not in ("model", "data", "_renderer")}
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        physics = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, physics, spec)
        state["_physics"] = physics
        return state

    def __setstate__(self, state):
        physics = state.pop("_physics")
        self.__dict__.update(state)
        self._build_simulation()
        self._renderer = None
        mujoco.mj_setState(self.model, self.data, physics, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(self.model, self.data)


def observation_bounds(layout, observe_block: bool, max_steps: int) -> tuple[np.ndarray,
                                                                            np.ndarray]:
    """Where each observation entry lies (for scaling a network's inputs): positions within
    the layout, the heading in [-pi, pi], velocities up to the fastest command (0.2 per 0.02 s
    step, 0.25 of turn per step), time up to the episode's limit, and the block inside the
    layout, from the floor to its resting height."""
    n_rows, n_cols = layout.shape
    (x0, y0), (x1, y1) = layout.centre(0, 0), layout.centre(n_rows - 1, n_cols - 1)
    half = layout.cell_size / 2
    dt = TIMESTEP * FRAME_SKIP
    speed, turn_rate = MOVE_SCALE * ACTION_HIGH[0] / dt, ACTION_HIGH[1] / dt
    low = [x0 - half, y0 - half, -math.pi, -speed, -speed, -turn_rate, 0.0]
    high = [x1 + half, y1 + half, math.pi, speed, speed, turn_rate, 0.001 * max_steps]
    if observe_block:
        top = layout.platform_height + 0.5 * layout.cell_size
        low += [x0 - half, y0 - half, 0.0]
        high += [x1 + half, y1 + half, top]
    return np.array(low), np.array(high)

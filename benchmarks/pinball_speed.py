"""Pinball speed: steps/s of the Gymnasium env, the one-ball numba step, the batched kernel
(64 and 1024 balls) and a pure-Python port of the same physics (the baseline), measured side by
side in one process on one core (Konidaris & Barto 2009; physics in specs/pinball.md).

Every variant runs the same work: the same --episodes (32) episodes of 1000 uniformly random
actions from the config's start (restarting at the goal), drawn in advance from one seed, each
variant a whole number of times (the baseline once, the batched kernel 8 or 32 times side by
side). The physics is deterministic, so every variant computes the same states in the same
proportions, and drawing actions is not timed. Each figure is the best of --repeats runs
(other jobs on a shared machine only ever slow a run down).

The baseline is written the way the existing ports are (rlpy, the original Java): a ball and
obstacle objects with methods, rlpy's trigonometric reflection, here on plain Python floats and
lists, no numpy in the hot loop. A second pure-Python row, the kernel's arithmetic flattened
into one function on locals, shows how much of the ratio is the objects' overhead: it is a
tighter baseline than any existing port.

    python benchmarks/pinball_speed.py            # the table
    python benchmarks/pinball_speed.py --json     # one JSON object: steps/s and ratios
    python benchmarks/pinball_speed.py --out docs/results/pinball_speed.json   # table + file
"""

from __future__ import annotations

import argparse
import datetime
import math
import os
import platform
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

CONFIGS = ("pinball_medium_gp1", "pinball_hard_single")
EPISODE_STEPS = 1000
# Thrust directions of actions 0..4 (+x, +y, -x, -y, none).
EFFECTS = ((1, 0), (0, 1), (-1, 0), (0, -1), (0, 0))


# --- the baseline: a straightforward pure-Python port -----------------------------------------


class PyBall:
    """The ball, as rlpy's BallModel, on Python floats."""

    DRAG = 0.995

    def __init__(self, x: float, y: float, xdot: float, ydot: float, radius: float):
        self.position = [x, y]
        self.xdot = xdot
        self.ydot = ydot
        self.radius = radius

    def add_impulse(self, dx: float, dy: float) -> None:
        self.xdot = self._clip(self.xdot + dx / 5.0)
        self.ydot = self._clip(self.ydot + dy / 5.0)

    def add_drag(self) -> None:
        self.xdot *= self.DRAG
        self.ydot *= self.DRAG

    def step(self) -> None:
        self.position[0] += self.xdot * self.radius / 20.0
        self.position[1] += self.ydot * self.radius / 20.0

    @staticmethod
    def _clip(v: float, low: float = -2.0, high: float = 2.0) -> float:
        return high if v > high else low if v < low else v


class PyObstacle:
    """A polygon, as rlpy's PinballObstacle: box test, edge projections, the effect of a hit."""

    def __init__(self, points: list[tuple[float, float]]):
        self.points = points
        self.edges = list(zip(points, points[1:] + points[:1], strict=True))
        self.min_x = min(p[0] for p in points)
        self.max_x = max(p[0] for p in points)
        self.min_y = min(p[1] for p in points)
        self.max_y = max(p[1] for p in points)
        self.double_collision = False
        self.intercept = None

    def collision(self, ball: PyBall) -> bool:
        self.double_collision = False
        x, y = ball.position
        r = ball.radius
        if x - r > self.max_x or x + r < self.min_x or y - r > self.max_y or y + r < self.min_y:
            return False
        found = False
        for edge in self.edges:
            if self.intersect_edge(edge, ball):
                if found:
                    self.double_collision = True
                self.intercept = edge
                found = True
        return found

    def collision_effect(self, ball: PyBall) -> tuple[float, float]:
        if self.double_collision:
            return -ball.xdot, -ball.ydot
        # rlpy's reflection, by angles: the edge direction pointing right, the velocity's angle
        # to it mirrored. Equal to v - 2 (v.n) n (the kernel's form) within 1e-14.
        (ax, ay), (bx, by) = self.intercept
        edge = (bx - ax, by - ay) if bx - ax >= 0.0 else (ax - bx, ay - by)
        theta = self.angle((ball.xdot, ball.ydot), edge) - math.pi
        if theta < 0.0:
            theta += 2.0 * math.pi
        theta += self.angle((-1.0, 0.0), edge)
        if theta > 2.0 * math.pi:
            theta -= 2.0 * math.pi
        speed = math.sqrt(ball.xdot * ball.xdot + ball.ydot * ball.ydot)
        return speed * math.cos(theta), speed * math.sin(theta)

    @staticmethod
    def angle(v1: tuple[float, float], v2: tuple[float, float]) -> float:
        diff = math.atan2(v1[0], v1[1]) - math.atan2(v2[0], v2[1])
        return diff + 2.0 * math.pi if diff < 0.0 else diff

    def intersect_edge(self, edge, ball: PyBall) -> bool:
        (ax, ay), (bx, by) = edge
        dx, dy = bx - ax, by - ay
        length2 = dx * dx + dy * dy
        if length2 == 0.0:
            return False
        x, y = ball.position
        t = ((x - ax) * dx + (y - ay) * dy) / length2
        t = 1.0 if t > 1.0 else 0.0 if t < 0.0 else t
        qx, qy = ax + dx * t, ay + dy * t
        if (x - qx) ** 2 + (y - qy) ** 2 > ball.radius * ball.radius:
            return False
        angle = self.angle((qx - x, qy - y), (ball.xdot, ball.ydot))
        if angle > math.pi:
            angle = 2.0 * math.pi - angle
        return angle <= math.pi / 1.99


class PyPinball:
    """The model, as rlpy's PinballModel: 20 substeps, collisions, goal test, drag, bounds."""

    def __init__(self, config):
        self.radius = float(config.ball_radius)
        self.target = tuple(float(v) for v in config.target)
        self.obstacles = [PyObstacle([tuple(map(float, p)) for p in polygon.tolist()])
                          for polygon in config.polygons]

    def step(self, state, action: int) -> tuple[tuple[float, float, float, float], bool]:
        ball = PyBall(*state, self.radius)
        for i in range(20):
            if i == 0:
                ball.add_impulse(*EFFECTS[action])
            ball.step()
            n_hit = 0
            effect = (0.0, 0.0)
            for obstacle in self.obstacles:
                if obstacle.collision(ball):
                    effect = obstacle.collision_effect(ball)
                    n_hit += 1
            if n_hit == 1:
                ball.xdot, ball.ydot = effect
                if i == 19:
                    ball.step()
            elif n_hit > 1:
                ball.xdot, ball.ydot = -ball.xdot, -ball.ydot
            if self.at_goal(ball):
                return (*ball.position, ball.xdot, ball.ydot), True
        ball.add_drag()
        x, y = ball.position
        x = 0.95 if x > 1.0 else 0.05 if x < 0.0 else x
        y = 0.95 if y > 1.0 else 0.05 if y < 0.0 else y
        return (x, y, ball.xdot, ball.ydot), False

    def at_goal(self, ball: PyBall) -> bool:
        tx, ty, tr = self.target
        return math.sqrt((ball.position[0] - tx) ** 2 + (ball.position[1] - ty) ** 2) < tr


def flat_step(state, action, radius, target, obstacles):
    """The kernel's arithmetic (mirror reflection) in one function on locals; `obstacles` is
    PyPinball.obstacles."""
    x, y, vx, vy = state
    tx, ty, tr = target
    r2 = radius * radius
    limit = math.pi / 1.99
    for i in range(20):
        if i == 0:
            vx = min(max(vx + EFFECTS[action][0] / 5.0, -2.0), 2.0)
            vy = min(max(vy + EFFECTS[action][1] / 5.0, -2.0), 2.0)
        x += vx * radius / 20.0
        y += vy * radius / 20.0
        n_hit = 0
        nvx = nvy = 0.0
        for ob in obstacles:
            if x - radius > ob.max_x or x + radius < ob.min_x or y - radius > ob.max_y \
                    or y + radius < ob.min_y:
                continue
            hits = 0
            ex = ey = 0.0
            for (ax, ay), (bx, by) in ob.edges:
                dx, dy = bx - ax, by - ay
                length2 = dx * dx + dy * dy
                if length2 == 0.0:
                    continue
                t = ((x - ax) * dx + (y - ay) * dy) / length2
                t = 1.0 if t > 1.0 else 0.0 if t < 0.0 else t
                qx, qy = ax + dx * t, ay + dy * t
                if (x - qx) ** 2 + (y - qy) ** 2 > r2:
                    continue
                angle = math.atan2(qx - x, qy - y) - math.atan2(vx, vy)
                if angle < 0.0:
                    angle += 2.0 * math.pi
                if angle > math.pi:
                    angle = 2.0 * math.pi - angle
                if angle <= limit:
                    hits += 1
                    ex, ey = dx, dy
            if hits:
                n_hit += 1
                if hits == 1:
                    c = 2.0 * (vx * ey - vy * ex) / (ex * ex + ey * ey)
                    nvx, nvy = vx - c * ey, vy + c * ex
                else:
                    nvx, nvy = -vx, -vy
        if n_hit == 1:
            vx, vy = nvx, nvy
            if i == 19:
                x += vx * radius / 20.0
                y += vy * radius / 20.0
        elif n_hit > 1:
            vx, vy = -vx, -vy
        if math.sqrt((x - tx) ** 2 + (y - ty) ** 2) < tr:
            return (x, y, vx, vy), True
    vx *= 0.995
    vy *= 0.995
    x = 0.95 if x > 1.0 else 0.05 if x < 0.0 else x
    y = 0.95 if y > 1.0 else 0.05 if y < 0.0 else y
    return (x, y, vx, vy), False


# --- the variants ------------------------------------------------------------------------------


def run_python(config, actions: np.ndarray, flat: bool) -> int:
    """Episodes of the pure-Python port; `actions` is (episodes, EPISODE_STEPS)."""
    model = PyPinball(config)
    start = tuple(config.start_state.tolist())
    n = 0
    for row in actions.tolist():
        state = start
        for a in row:
            if flat:
                state, done = flat_step(state, a, model.radius, model.target, model.obstacles)
            else:
                state, done = model.step(state, a)
            n += 1
            if done:
                state = start
    return n


def run_single(config, actions: np.ndarray) -> int:
    from covering.envs.pinball import step_ball

    geometry = config.geometry
    x0, y0, vx0, vy0 = config.start_state.tolist()
    n = 0
    for row in actions.tolist():
        x, y, vx, vy = x0, y0, vx0, vy0
        for a in row:
            x, y, vx, vy, done = step_ball(x, y, vx, vy, a, *geometry)
            n += 1
            if done:
                x, y, vx, vy = x0, y0, vx0, vy0
    return n


def run_batch(config, actions: np.ndarray) -> int:
    """All episodes at once, one kernel call per time step; `actions` is (balls, steps)."""
    from covering.envs.pinball.physics import step_batch_into

    geometry = config.geometry
    states = np.tile(config.start_state, (len(actions), 1))
    terminated = np.zeros(len(actions), dtype=bool)
    by_time = np.ascontiguousarray(actions.T)
    for a in by_time:
        step_batch_into(states, a, *geometry, states, terminated)
        if terminated.any():
            states[terminated] = config.start_state
    return actions.size


def run_env(config, actions: np.ndarray) -> int:
    """The registered env through gymnasium.make (its checker, order and time-limit wrappers)."""
    import gymnasium as gym

    import covering  # noqa: F401  (registers the environments)

    env = gym.make("covering/Pinball-v0", config=config.name,
                   max_episode_steps=EPISODE_STEPS)
    n = 0
    for row in actions.tolist():
        env.reset(seed=0)
        for a in row:
            _, _, terminated, truncated, _ = env.step(a)
            n += 1
            if terminated:
                env.reset()
            elif truncated:
                break
    return n


VARIANTS = {
    # name: (runner, episodes it runs as a multiple of the pool, description)
    "python": (lambda c, a: run_python(c, a, flat=False), 1,
               "pure Python, objects like rlpy (baseline)"),
    "python_flat": (lambda c, a: run_python(c, a, flat=True), 1,
                    "pure Python, one flat function"),
    "env": (run_env, 8, "Gymnasium env (gym.make), random actions"),
    "single": (run_single, 16, "numba step_ball, one ball per call"),
    "batch64": (run_batch, 256, "numba step_batch, 64 balls per call"),
    "batch1024": (run_batch, 1024, "numba step_batch, 1024 balls per call"),
}


def measure(config_name: str, repeats: int, pool: int, seed: int) -> dict[str, float]:
    """Best steps/s of every variant; each runs the same `pool` episodes a whole number of
    times (the batched ones 256 or 1024 episodes, so `pool` must divide 256), which makes
    the work per step the same in every variant, not only in expectation."""
    from covering.envs.pinball import load_config

    config = load_config(config_name)
    episodes = np.random.default_rng(seed).integers(0, 5, size=(pool, EPISODE_STEPS))
    # Load (or compile) the kernels before any clock starts.
    run_single(config, episodes[:1, :10])
    run_batch(config, episodes[:2, :10])
    run_env(config, episodes[:1, :10])
    rates = {}
    for name, (runner, multiple, _) in VARIANTS.items():
        count = multiple if name.startswith("batch") else multiple * pool
        actions = np.tile(episodes, (count // pool, 1))
        if name == "batch64":
            chunks = [actions[i:i + 64] for i in range(0, count, 64)]
        else:
            chunks = [actions]
        best = 0.0
        for _ in range(repeats):
            started = time.perf_counter()
            steps = sum(runner(config, chunk) for chunk in chunks)
            best = max(best, steps / (time.perf_counter() - started))
        rates[name] = best
    return rates


def _version(package: str) -> str:
    from importlib.metadata import version

    return version(package)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object instead")
    parser.add_argument("--out", type=str, default=None,
                        help="also write the results (JSON) to this file")
    parser.add_argument("--repeats", type=int, default=3, help="best of this many runs")
    parser.add_argument("--episodes", type=int, default=32,
                        help="distinct 1000-step episodes every variant runs (divides 256; "
                             "1 for a smoke run)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random actions")
    args = parser.parse_args(argv)
    if args.episodes < 1 or 256 % args.episodes:
        parser.error(f"--episodes must divide 256, got {args.episodes}")

    results = {}
    for config_name in CONFIGS:
        rates = measure(config_name, args.repeats, args.episodes, args.seed)
        base = rates["python"]
        results[config_name] = {name: {"steps_per_s": rate, "ratio": rate / base}
                                for name, rate in rates.items()}
    meta = {"command": " ".join([os.path.basename(sys.executable), *sys.argv]),
            "platform": platform.platform(), "python": platform.python_version(),
            "numpy": np.__version__, "numba": _version("numba"),
            "cpu_count": os.cpu_count(), "date": datetime.date.today().isoformat(),
            "episode_steps": EPISODE_STEPS, "repeats": args.repeats, "episodes": args.episodes,
            "seed": args.seed,
            "variants": {name: desc for name, (_, _, desc) in VARIANTS.items()}}
    lines = [f"Pinball steps/s, one core, best of {args.repeats} ({meta['platform']}, "
             f"{meta['cpu_count']} CPUs, {meta['date']})",
             f"{'variant':<44}" + "".join(f"{c:>30}" for c in CONFIGS)]
    for name, (_, _, desc) in VARIANTS.items():
        cells = [results[c][name] for c in CONFIGS]
        lines.append(f"{desc:<44}" + "".join(f"{r['steps_per_s']:>18,.0f} "
                                             f"({r['ratio']:>7.1f}x)" for r in cells))
    # benchmarks/ is on sys.path when this file runs as a script
    from common import report

    report(args.out, args.json, results, meta, "\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())

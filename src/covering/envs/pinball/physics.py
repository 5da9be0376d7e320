"""Pinball physics (Konidaris & Barto 2009) as numba kernels: one ball, or N balls per call.

A faithful port of rlpy's Pinball, the physics of the deep covering options experiments
(specs/pinball.md, "One step"); it replays rlpy's golden trajectories to within 1e-9. One step
of action a from (x, y, xdot, ydot):

1. Twenty substeps. On the first, v += e(a) / 5, each component clipped to [-2, 2] (the only
   clip). Each substep moves position += v * r / 20, then counts collisions per obstacle, then
   tests the goal (centre strictly inside the target circle ends the episode at once).
2. Drag v *= 0.995, then the bounds fallback (x > 1 -> 0.95, x < 0 -> 0.05, same for y).

Collisions, per obstacle, at the new position with the velocity of the substep: an edge is hit
when its closest point q satisfies |c - q| <= r and the angle between q - c and v is at most
pi / 1.99. One hit edge reflects v about it; two or more (a vertex, a concave corner) give -v.
Exactly one obstacle hit applies its effect (and, on substep 19, moves one extra substep); two
or more give -v, so overlapping walls and the duplicated polygon of pinball_medium*.cfg
reverse the ball. The position is never corrected.

Speed without changing a number: rlpy tests every edge of every obstacle whose box overlaps
the ball's, on every substep. Here each step first lists the edges the ball can reach during
that step (collisions only turn v, so after the impulse |v| bounds the distance travelled), and
the substeps test only those, usually none. An edge left out could not have come within r, so
the counts, and hence every state, are the ones of the full test.

`step_ball` is pure (scalars in, scalars out, no hidden state); it, `step`, `step_batch` and
the Gymnasium environments all run `_step`, so every path does the same arithmetic.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from covering.envs.pinball.config import Geometry, PinballConfig

N_ACTIONS = 5
ACTION_NAMES = ("+x", "+y", "-x", "-y", "none")
ACTION_NONE = 4
# Thrust directions of actions 0..4; the impulse is effect / 5 (rlpy's add_impulse).
EFFECT_X = (1.0, 0.0, -1.0, 0.0, 0.0)
EFFECT_Y = (0.0, 1.0, 0.0, -1.0, 0.0)
SUBSTEPS = 20
SPEED_CLIP = 2.0
DRAG = 0.995
# An edge within reach counts only if the ball is not moving away from it; rlpy's threshold is
# pi / 1.99 (about 90.45 degrees), so a ball moving exactly parallel still collides.
APPROACH_LIMIT = math.pi / 1.99
TWO_PI = 2.0 * math.pi

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}


@numba.njit(**_JIT)
def _clip(v):
    if v > SPEED_CLIP:
        return SPEED_CLIP
    if v < -SPEED_CLIP:
        return -SPEED_CLIP
    return v


@numba.njit(**_JIT)
def _edge_hit(x, y, vx, vy, radius, ax, ay, bx, by):
    """Whether the ball at (x, y) moving (vx, vy) collides with the segment a -> b."""
    dx = bx - ax
    dy = by - ay
    length2 = dx * dx + dy * dy
    if length2 == 0.0:
        # rlpy's projection is 0/0 = nan here and nan never compares as a hit.
        return False
    t = ((x - ax) * dx + (y - ay) * dy) / length2
    if t > 1.0:
        t = 1.0
    elif t < 0.0:
        t = 0.0
    qx = ax + dx * t
    qy = ay + dy * t
    ox = x - qx
    oy = y - qy
    if ox * ox + oy * oy > radius * radius:
        return False
    # rlpy's _angle(q - c, v): atan2 takes (x, y) in that order there; kept for the threshold.
    angle = math.atan2(qx - x, qy - y) - math.atan2(vx, vy)
    if angle < 0.0:
        angle += TWO_PI
    if angle > math.pi:
        angle = TWO_PI - angle
    return angle <= APPROACH_LIMIT


@numba.njit(**_JIT)
def _step(x, y, vx, vy, action, radius, target_x, target_y, target_r, boxes, edges,
          edge_boxes, offsets, scratch):
    """`step_ball` with caller-provided scratch space (int64, n_edges + 2 n_obstacles)."""
    if action < 0 or action >= N_ACTIONS:
        raise ValueError("Pinball action must be an integer in 0..4")
    # Substep 0's impulse, hoisted out of the loop (it precedes substep 0's move).
    vx = _clip(vx + EFFECT_X[action] / 5.0)
    vy = _clip(vy + EFFECT_Y[action] / 5.0)

    # Collisions keep |v|, so during this step the centre stays within `travel` of (x, y)
    # (20 substeps plus the extra one). An edge whose box lies farther than travel + r cannot
    # be hit, so it is left out of the substep loop. The 1e-6 margin dwarfs rounding: the
    # result is the one of testing every edge of every obstacle at every substep, as rlpy does.
    reach = radius + (SUBSTEPS + 1) * math.sqrt(vx * vx + vy * vy) * radius / 20.0 + 1e-6
    n_obstacles = boxes.shape[0]
    near_obstacle = scratch[:n_obstacles]
    near_end = scratch[n_obstacles:2 * n_obstacles]
    near_edge = scratch[2 * n_obstacles:]
    n_near = 0
    n_near_edges = 0
    for p in range(n_obstacles):
        if (x - reach > boxes[p, 1] or x + reach < boxes[p, 0]
                or y - reach > boxes[p, 3] or y + reach < boxes[p, 2]):
            continue
        before = n_near_edges
        for e in range(offsets[p], offsets[p + 1]):
            if not (x - reach > edge_boxes[e, 1] or x + reach < edge_boxes[e, 0]
                    or y - reach > edge_boxes[e, 3] or y + reach < edge_boxes[e, 2]):
                near_edge[n_near_edges] = e
                n_near_edges += 1
        if n_near_edges > before:
            near_obstacle[n_near] = p
            near_end[n_near] = n_near_edges
            n_near += 1
    # sqrt(d2) < r exactly as rlpy tests it, but only where d2 is close enough to matter.
    goal_r2 = (target_r * (1.0 + 1e-9)) ** 2

    for i in range(SUBSTEPS):
        # rlpy computes xDot * radius / 20 left to right; keep that order for bitwise parity.
        x += vx * radius / 20.0
        y += vy * radius / 20.0
        n_obstacles_hit = 0
        new_vx = 0.0
        new_vy = 0.0
        first = 0
        for k in range(n_near):
            p = near_obstacle[k]
            end = near_end[k]
            # rlpy's bounding-box test of the obstacle against the ball's box.
            if (x - radius > boxes[p, 1] or x + radius < boxes[p, 0]
                    or y - radius > boxes[p, 3] or y + radius < boxes[p, 2]):
                first = end
                continue
            n_edges_hit = 0
            ex = 0.0
            ey = 0.0
            for j in range(first, end):
                e = near_edge[j]
                if _edge_hit(x, y, vx, vy, radius, edges[e, 0], edges[e, 1], edges[e, 2],
                             edges[e, 3]):
                    n_edges_hit += 1
                    ex = edges[e, 2] - edges[e, 0]
                    ey = edges[e, 3] - edges[e, 1]
            first = end
            if n_edges_hit == 0:
                continue
            n_obstacles_hit += 1
            if n_edges_hit == 1:
                # Mirror about the edge: v - 2 (v.n) n with n = (ey, -ex) / |e|. rlpy writes it
                # with angles and trigonometry; the two agree to 1e-14 (specs/pinball.md).
                c = 2.0 * (vx * ey - vy * ex) / (ex * ex + ey * ey)
                new_vx = vx - c * ey
                new_vy = vy + c * ex
            else:
                new_vx = -vx
                new_vy = -vy
        if n_obstacles_hit == 1:
            vx = new_vx
            vy = new_vy
            if i == SUBSTEPS - 1:
                x += vx * radius / 20.0
                y += vy * radius / 20.0
        elif n_obstacles_hit > 1:
            vx = -vx
            vy = -vy
        gx = x - target_x
        gy = y - target_y
        d2 = gx * gx + gy * gy
        if d2 < goal_r2 and math.sqrt(d2) < target_r:
            return x, y, vx, vy, True

    vx *= DRAG
    vy *= DRAG
    if x > 1.0:
        x = 0.95
    if x < 0.0:
        x = 0.05
    if y > 1.0:
        y = 0.95
    if y < 0.0:
        y = 0.05
    return x, y, vx, vy, False


@numba.njit(**_JIT)
def _scratch(boxes, edges):
    return np.empty(edges.shape[0] + 2 * boxes.shape[0], dtype=np.int64)


@numba.njit(**_JIT)
def step_ball(x, y, vx, vy, action, radius, target_x, target_y, target_r, boxes, edges,
              edge_boxes, offsets):
    """One step of one ball. Returns (x, y, xdot, ydot, terminated).

    Arguments after `action` are the fields of `config.geometry`, so a caller writes
    `step_ball(x, y, vx, vy, a, *config.geometry)`. On the goal step the state is the one at
    the substep where the goal test fired (no drag, no bounds fallback).
    """
    return _step(x, y, vx, vy, action, radius, target_x, target_y, target_r, boxes, edges,
                 edge_boxes, offsets, _scratch(boxes, edges))


@numba.njit(**_JIT)
def step_batch_into(states, actions, radius, target_x, target_y, target_r, boxes, edges,
                    edge_boxes, offsets, next_states, terminated):
    """One step of N balls: states (N, 4), actions (N,) -> next_states (N, 4), terminated (N,).

    The outputs may alias the inputs (each row is read before it is written).
    """
    scratch = _scratch(boxes, edges)
    for b in range(states.shape[0]):
        x, y, vx, vy, done = _step(states[b, 0], states[b, 1], states[b, 2], states[b, 3],
                                   actions[b], radius, target_x, target_y, target_r, boxes,
                                   edges, edge_boxes, offsets, scratch)
        next_states[b, 0] = x
        next_states[b, 1] = y
        next_states[b, 2] = vx
        next_states[b, 3] = vy
        terminated[b] = done


def geometry_of(config: PinballConfig | Geometry) -> Geometry:
    return config if isinstance(config, Geometry) else config.geometry


def step(state, action: int, config: PinballConfig | Geometry) -> tuple[np.ndarray, bool]:
    """One step of one ball from a 4-vector: returns (next_state (4,) float64, terminated)."""
    x, y, vx, vy = (float(v) for v in state)
    *next_state, done = step_ball(x, y, vx, vy, _action(action), *geometry_of(config))
    return np.array(next_state, dtype=np.float64), bool(done)


def step_batch(states, actions, config: PinballConfig | Geometry,
               out: tuple[np.ndarray, np.ndarray] | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """One step of N balls in one call: returns (next_states (N, 4) float64, terminated (N,)).

    `out=(next_states, terminated)` writes into preallocated arrays (they may be `states`).
    """
    states = np.ascontiguousarray(states, dtype=np.float64)
    if states.ndim != 2 or states.shape[1] != 4:
        raise ValueError(f"states must have shape (N, 4), got {states.shape}")
    actions = np.asarray(actions)
    if actions.shape != (len(states),) or not np.issubdtype(actions.dtype, np.integer):
        raise ValueError(f"actions must be {len(states)} integers, got shape {actions.shape} "
                         f"dtype {actions.dtype}")
    if len(actions) and (actions.min() < 0 or actions.max() >= N_ACTIONS):
        raise ValueError("Pinball actions must be integers in 0..4")
    if out is None:
        out = (np.empty_like(states), np.empty(len(states), dtype=np.bool_))
    step_batch_into(states, actions.astype(np.int64, copy=False), *geometry_of(config), *out)
    return out


def _action(action) -> int:
    if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)) \
            or not 0 <= action < N_ACTIONS:
        raise ValueError(f"Pinball action must be an integer in 0..4, got {action!r}")
    return int(action)

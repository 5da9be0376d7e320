"""The MJCF model of a point task, built from its layout (a pure function: layout -> XML).

The robot is HIRO's point (`../shared/data/mujoco/hiro-point.xml`): a sphere of radius 0.5 with
an arrow showing its heading, on slide joints in x and y and a hinge about z. HIRO sets its
position by hand and checks walls itself, ignoring the radius and the chasm; here velocity
actuators drive it and MuJoCo resolves every contact, so walls stop it, it pushes the block by
contact, and in PointFall (a vertical slide joint, gravity) it really falls.

Collision groups keep the contact set small: the floor touches only an elevated robot (which
can fall onto it); walls and platforms touch the robot and the block; the robot touches the
block. Every contact is frictionless (condim 1 on every geom: a contact takes the larger of
its two geoms' condim): nothing but the normal force acts on the robot,
so it cannot hold itself up against a chasm wall and never climbs out, and the block slides
until its joints' damping stops it, and drops into the chasm without catching on a wall.
"""

from __future__ import annotations

from covering.envs.point.layouts import Layout

TIMESTEP = 0.01
FRAME_SKIP = 2
"""Physics steps per env step: 0.02 s per env step, HIRO's timestep."""

ROBOT_RADIUS = 0.5
ROBOT_MASS = 1.0
TRANSLATION_GAIN = 20.0
"""Velocity actuator gain in x and y: a time constant of mass / gain = 0.05 s (2.5 env steps)
to reach the commanded velocity, and a push of at most gain * 10 on a wall (about 0.07 of
contact penetration)."""
ROTATION_GAIN = 1000.0
"""The heading's velocity actuator: 100 times inertia / timestep, so the heading turns by the
commanded amount within the step (nothing resists a turn: the sphere is frictionless)."""
GRAVITY = 100.0
"""Ten times Earth's, in units of a cell of 4: at full speed (10 units/s) the robot would
otherwise sail most of the way over a chasm 4 wide and ride the far edge out of it. At 100 it
drops below the platforms within a quarter of a cell past the edge."""
BLOCK_MASS = 0.2
BLOCK_DAMPING = 5.0
"""Damping of the block's horizontal slide joints: once the robot stops pushing, the block
stops within about mass / damping = 0.04 s instead of sliding on."""
BLOCK_SHRINK = 0.99
"""The block is 0.99 of a cell wide (HIRO)."""
FALL_BLOCK_LENGTH = 0.9
"""In PointFall the block is 0.9 of a cell along y, the way it is pushed. At HIRO's 0.99 it
leaves the near edge 0.04 short of the far one, so a pushed block slides over the chasm onto the
far platform instead of dropping in (it falls 0.002 in that gap). At 0.9 it drops, and the
bridge's gaps (0.4 in all) are narrower than the robot (1.0)."""

_ROBOT_BITS = {False: 'contype="1" conaffinity="1"', True: 'contype="3" conaffinity="3"'}
_FLOOR_BITS = 'contype="2" conaffinity="2"'
_SOLID_BITS = 'contype="1" conaffinity="1"'


def _box(name: str, x: float, y: float, z: float, hx: float, hy: float, hz: float,
         rgba: str) -> str:
    return (f'<geom name="{name}" type="box" pos="{x:g} {y:g} {z:g}" '
            f'size="{hx:g} {hy:g} {hz:g}" rgba="{rgba}" {_SOLID_BITS}/>')


def model_xml(layout: Layout) -> str:
    """The MJCF text of `layout`'s task."""
    s = layout.cell_size
    half = s / 2
    platform = layout.platform_height
    wall_height = platform + 0.5 * s
    n_rows, n_cols = layout.shape
    centre_x, centre_y = layout.centre((n_rows - 1) / 2, (n_cols - 1) / 2)
    extent = max(n_rows, n_cols) * s
    geoms = [f'<geom name="floor" type="plane" pos="{centre_x:g} {centre_y:g} 0" '
             f'size="{extent:g} {extent:g} 0.1" rgba="0.8 0.9 0.8 1" {_FLOOR_BITS}/>']
    for i, j in layout.cells("1"):
        x, y = layout.centre(i, j)
        geoms.append(_box(f"wall_{i}_{j}", x, y, wall_height / 2, half, half, wall_height / 2,
                          "0.4 0.4 0.4 1"))
    if layout.elevated:
        for i, j in layout.cells("0rB"):
            x, y = layout.centre(i, j)
            geoms.append(_box(f"platform_{i}_{j}", x, y, platform / 2, half, half, platform / 2,
                              "0.7 0.7 0.6 1"))
    bodies = [_robot(layout)]
    if layout.block_axes:
        bodies.append(_block(layout))
    goal_x, goal_y = layout.goal
    marker = (f'<site name="goal" pos="{goal_x:g} {goal_y:g} {platform + 0.05:g}" '
              f'type="cylinder" size="0.5 0.05" rgba="0.9 0.2 0.2 0.6"/>')
    actuators = [
        f'<velocity name="vx" joint="slide_x" kv="{TRANSLATION_GAIN:g}"/>',
        f'<velocity name="vy" joint="slide_y" kv="{TRANSLATION_GAIN:g}"/>',
        f'<velocity name="vrot" joint="rot" kv="{ROTATION_GAIN:g}"/>',
    ]
    return "\n".join([
        f'<mujoco model="point-{layout.name}">',
        '  <compiler angle="radian" inertiafromgeom="true"/>',
        f'  <option timestep="{TIMESTEP:g}" integrator="implicitfast" '
        f'gravity="0 0 {-GRAVITY:g}"/>',
        '  <default><geom condim="1"/></default>',   # frictionless: see the docstring
        '  <visual><global offwidth="512" offheight="512"/>'
        '<headlight ambient="0.5 0.5 0.5" diffuse="0.3 0.3 0.3"/></visual>',
        '  <worldbody>',
        f'    <light directional="true" pos="{centre_x:g} {centre_y:g} 30" dir="0 0 -1"/>',
        f'    <camera name="top" pos="{centre_x:g} {centre_y:g} {1.1 * extent + 4:g}" '
        'xyaxes="1 0 0 0 1 0" fovy="60"/>',
        *(f"    {g}" for g in geoms),
        f"    {marker}",
        *(f"    {b}" for b in bodies),
        '  </worldbody>',
        '  <actuator>',
        *(f"    {a}" for a in actuators),
        '  </actuator>',
        '</mujoco>',
    ])


def _robot(layout: Layout) -> str:
    z = layout.platform_height + ROBOT_RADIUS
    vertical = '<joint name="slide_z" type="slide" axis="0 0 1"/>' if layout.elevated else ""
    return (f'<body name="robot" pos="0 0 {z:g}">'
            '<joint name="slide_x" type="slide" axis="1 0 0"/>'
            '<joint name="slide_y" type="slide" axis="0 1 0"/>'
            f"{vertical}"
            '<joint name="rot" type="hinge" axis="0 0 1"/>'
            f'<geom name="robot" type="sphere" size="{ROBOT_RADIUS:g}" mass="{ROBOT_MASS:g}" '
            f'rgba="0.8 0.6 0.4 1" {_ROBOT_BITS[layout.elevated]}/>'
            '<geom name="arrow" type="box" pos="0.6 0 0" size="0.5 0.1 0.1" density="0" '
            'contype="0" conaffinity="0" rgba="0.3 0.2 0.1 1"/>'
            '</body>')


def _block(layout: Layout) -> str:
    (i, j), = layout.cells("B")
    x, y = layout.centre(i, j)
    half_x = BLOCK_SHRINK * layout.cell_size / 2
    half_y = (FALL_BLOCK_LENGTH if layout.elevated else BLOCK_SHRINK) * layout.cell_size / 2
    height = 0.5 * layout.cell_size
    z = layout.platform_height + height / 2
    joints = []
    for axis in layout.block_axes:
        direction = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}[axis]
        if axis == "z":   # drops by at most the platform height: then it is a bridge
            joints.append(f'<joint name="block_z" type="slide" axis="{direction}" limited="true" '
                          f'range="{-layout.platform_height:g} 0"/>')
        else:
            joints.append(f'<joint name="block_{axis}" type="slide" axis="{direction}" '
                          f'damping="{BLOCK_DAMPING:g}"/>')
    return (f'<body name="block" pos="{x:g} {y:g} {z:g}">{"".join(joints)}'
            f'<geom name="block" type="box" size="{half_x:g} {half_y:g} {height / 2:g}" '
            f'mass="{BLOCK_MASS:g}" rgba="0.2 0.4 0.8 1" {_SOLID_BITS}/></body>')

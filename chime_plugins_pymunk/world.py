"""The pymunk simulation of the room: bodies, joints, and driving the robot.

Top-down, zero gravity, centimetres. Floor friction is the pymunk "tank"
demo's trick: every movable body is tied to the static body by a PivotJoint
and a GearJoint with ``max_bias = 0`` (no position correction, so they only
damp velocity) and a finite ``max_force`` (the friction force). The robot is
driven the same way, through joints to a kinematic *control body* whose
velocity is the one the wheels command in the robot's current heading frame:
the joints' ``max_force`` is the wheels' traction, so walls, obstacles and
objects really stop or slow the robot, and it can never pass through them.

Determinism (measured with pymunk 7.4): one thread, the baseline
contact solver, a fixed substep, no collision callbacks (nothing that breaks
copy/pickle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pymunk

from chime_plugins_pymunk.params import Point, RoomParams

__all__ = ["GRAVITY", "MovableObject", "RoomWorld"]

#: Standard gravity (cm/s²), only used to turn friction coefficients into forces.
GRAVITY = 981.0
#: Robot mass (kg) and the wheels' traction, as the drive joints' force limits.
ROBOT_MASS = 5.0
DRIVE_FORCE = 4000.0  # kg·cm/s²: 8x the floor friction of a default disc, so pushing slows the robot little
DRIVE_TORQUE = 50_000.0  # kg·cm²/s²: reaches a turn rate of 2.5 rad/s within one substep
#: Walls are thick static segments outside the room, so the inner faces lie exactly on x=0, x=width, y=0, y=height.
WALL_THICKNESS = 10.0
SHAPE_FRICTION = 0.4  # Coulomb friction between touching shapes (robot/object/wall/obstacle)

# Collision types, for anyone who wants to query the space (no callbacks are installed).
ROBOT, OBJECT, OBSTACLE, WALL, SPOT, WANDERER = 1, 2, 3, 4, 5, 6
#: Collision category of the wandering discs; their mask is empty, so they collide with nothing.
WANDERER_CATEGORY = 0b10


@dataclass
class MovableObject:
    """A pushable disc with its floor-friction joints; removed from the space while absent."""

    body: pymunk.Body
    shape: pymunk.Circle
    joints: tuple[pymunk.Constraint, pymunk.Constraint]
    present: bool = True

    @property
    def parts(self) -> tuple:
        return (self.body, self.shape, *self.joints)


class RoomWorld:
    """The pymunk space of one room and the handles to what is in it."""

    def __init__(self, p: RoomParams) -> None:
        self.params = p
        self.dt = 1.0 / p.substep_hz
        space = pymunk.Space(threaded=False)
        space.threads = 1
        space.solver_mode = pymunk.SolverMode.BASELINE  # explicit: a later pymunk may default to AUTO (SIMD)
        space.gravity = (0.0, 0.0)
        self.space = space
        static = space.static_body
        self._add_walls(p)
        for c in p.obstacle_positions:
            shape = pymunk.Circle(static, p.obstacle_radius, tuple(c))
            shape.friction = SHAPE_FRICTION
            shape.collision_type = OBSTACLE
            space.add(shape)
        # Spots are sensors: they detect overlap but never push back (paper §III-B: "not solid").
        self.spots: list[pymunk.Circle] = []
        self.spot_present: list[bool] = []
        for c in p.spot_positions:
            shape = pymunk.Circle(static, p.spot_radius, tuple(c))
            shape.sensor = True
            shape.collision_type = SPOT
            space.add(shape)
            self.spots.append(shape)
            self.spot_present.append(True)

        self.robot = pymunk.Body(ROBOT_MASS, pymunk.moment_for_circle(ROBOT_MASS, 0.0, p.robot_radius))
        self.robot.position = tuple(p.robot_position)
        self.robot.angle = p.robot_heading
        robot_shape = pymunk.Circle(self.robot, p.robot_radius)
        robot_shape.friction = SHAPE_FRICTION
        robot_shape.collision_type = ROBOT
        self.control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.control.position = tuple(p.robot_position)
        space.add(self.robot, robot_shape, self.control)
        space.add(*_friction_joints(self.control, self.robot, DRIVE_FORCE, DRIVE_TORQUE))

        self.objects: list[MovableObject] = []
        moment = pymunk.moment_for_circle(p.object_mass, 0.0, p.object_radius)
        friction = p.object_floor_friction * p.object_mass * GRAVITY
        for c in p.object_positions:
            body = pymunk.Body(p.object_mass, moment)
            body.position = tuple(c)
            shape = pymunk.Circle(body, p.object_radius)
            shape.friction = SHAPE_FRICTION
            shape.collision_type = OBJECT
            # Rolling/spinning friction of a disc on the floor: torque ≈ (2/3)·r·F for uniform pressure.
            joints = _friction_joints(static, body, friction, friction * p.object_radius * 2.0 / 3.0)
            obj = MovableObject(body, shape, joints)
            space.add(*obj.parts)
            self.objects.append(obj)

        # Wandering discs: kinematic bodies moved by hand between primitives, their shapes sensors
        # that match no category, so no contact with anything is ever even considered.
        self.wanderers: list[pymunk.Body] = []
        for _ in range(p.wanderers):
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            shape = pymunk.Circle(body, p.wanderer_radius)
            shape.sensor = True
            shape.collision_type = WANDERER
            shape.filter = pymunk.ShapeFilter(categories=WANDERER_CATEGORY, mask=0)
            space.add(body, shape)
            self.wanderers.append(body)

    def _add_walls(self, p: RoomParams) -> None:
        h = WALL_THICKNESS / 2.0
        w, t = p.width, p.height
        # Segment centre lines half a thickness outside the room, long enough to close the corners.
        for a, b in [((-h, -h), (w + h, -h)), ((w + h, -h), (w + h, t + h)),
                     ((w + h, t + h), (-h, t + h)), ((-h, t + h), (-h, -h))]:
            seg = pymunk.Segment(self.space.static_body, a, b, h)
            seg.friction = SHAPE_FRICTION
            seg.collision_type = WALL
            self.space.add(seg)

    # -- driving -------------------------------------------------------------------------

    def drive(self, left: float, right: float, substeps: int) -> None:
        """Hold wheel speeds ``left``, ``right`` (cm/s) for ``substeps`` fixed steps.

        Differential drive: forward speed ``(l + r) / 2`` along the heading,
        turn rate ``(r - l) / wheel_base``. The only Python work per substep
        is reading the heading and setting the control body's velocity.

        Afterwards everything comes to rest (:meth:`come_to_rest`), so that an
        iteration's outcome depends only on the observed state and the
        command, not on velocity left over from the previous primitive.
        """
        v = 0.5 * (left + right)
        omega = (right - left) / self.params.wheel_base
        robot, control, step, dt = self.robot, self.control, self.space.step, self.dt
        control.position = robot.position  # keep it near (the joints ignore the offset: max_bias = 0)
        control.angle = robot.angle
        control.angular_velocity = omega
        if v == 0.0:
            control.velocity = (0.0, 0.0)
            for _ in range(substeps):
                step(dt)
        else:
            cos, sin = math.cos, math.sin
            for _ in range(substeps):
                a = robot.angle
                control.velocity = (v * cos(a), v * sin(a))
                step(dt)
        self.come_to_rest()

    def come_to_rest(self) -> None:
        """Stop every movable body: the wheels brake at the end of a primitive.

        The discs' floor friction would stop them within about three substeps
        anyway (a 25 cm/s disc slides about 0.6 cm); stopping them here keeps
        iterations Markov in what is observed.
        """
        for body in (self.robot, self.control, *(o.body for o in self.objects if o.present)):
            body.velocity = (0.0, 0.0)
            body.angular_velocity = 0.0

    # -- teleporting, removing, adding ---------------------------------------------------

    def place_robot(self, position: Point, heading: float) -> None:
        """Put the robot at rest at ``position`` facing ``heading``."""
        for body in (self.robot, self.control):
            body.position = tuple(position)
            body.angle = heading
            body.velocity = (0.0, 0.0)
            body.angular_velocity = 0.0
        self.space.reindex_shapes_for_body(self.robot)

    def place_object(self, index: int, position: Point) -> None:
        """Put object ``index`` at rest at ``position`` (whether or not it is present)."""
        body = self.objects[index].body
        body.position = tuple(position)
        body.angle = 0.0
        body.velocity = (0.0, 0.0)
        body.angular_velocity = 0.0
        if self.objects[index].present:
            self.space.reindex_shapes_for_body(body)

    def place_wanderer(self, index: int, position: Point) -> None:
        """Put wandering disc ``index`` at ``position`` (it touches nothing, so nothing else moves)."""
        body = self.wanderers[index]
        body.position = tuple(position)
        self.space.reindex_shapes_for_body(body)

    def remove_object(self, index: int) -> None:
        obj = self.objects[index]
        if obj.present:
            self.space.remove(*obj.parts)
            obj.present = False

    def add_object(self, index: int, position: Point) -> None:
        obj = self.objects[index]
        if not obj.present:
            self.place_object(index, position)
            self.space.add(*obj.parts)
            obj.present = True

    def set_spot(self, index: int, present: bool) -> None:
        if self.spot_present[index] != present:
            (self.space.add if present else self.space.remove)(self.spots[index])
            self.spot_present[index] = present

    # -- reading ----------------------------------------------------------------------

    def robot_pose(self) -> tuple[float, float, float]:
        """(x, y, heading) with heading wrapped into [-pi, pi)."""
        pos = self.robot.position
        return pos.x, pos.y, wrap_angle(self.robot.angle)

    def object_position(self, index: int) -> tuple[float, float]:
        pos = self.objects[index].body.position
        return pos.x, pos.y

    def wanderer_position(self, index: int) -> tuple[float, float]:
        pos = self.wanderers[index].position
        return pos.x, pos.y


def wrap_angle(a: float) -> float:
    """``a`` wrapped into ``[-pi, pi)``."""
    w = (a + math.pi) % (2.0 * math.pi) - math.pi
    return w if w < math.pi else -math.pi


def _friction_joints(
    anchor: pymunk.Body, body: pymunk.Body, max_force: float, max_torque: float
) -> tuple[pymunk.PivotJoint, pymunk.GearJoint]:
    """The tank demo's velocity-only joints: match ``anchor``'s velocity, with at most this force and torque."""
    pivot = pymunk.PivotJoint(anchor, body, (0.0, 0.0), (0.0, 0.0))
    pivot.max_bias = 0.0
    pivot.max_force = max_force
    gear = pymunk.GearJoint(anchor, body, 0.0, 1.0)
    gear.max_bias = 0.0
    gear.max_force = max_torque
    return pivot, gear

"""DrEAM teleoperation, section 4.3 (qt_planner.dream): the mapping (4.37)-(4.38), the scene
bounds (4.40), the phantom (4.39) as corrected (docs/ERRATA.md), and the scripted operator."""
import math

import numpy as np
import pytest

from qt_common.conventions import quaternion_multiply
from qt_common.geofence import Geofence
from qt_planner.dream import (Q_REAL_FROM_VIRTUAL, ScriptedOperator, Teleoperation, conjugate,
                              rotate, virtual_attitude)

SCENE = Geofence((-2.0, 0.0, -2.0), (2.0, 2.5, 2.0))
RNG = np.random.default_rng(7)


def test_4_37_maps_a_virtual_x_y_z_onto_the_real_z_x_y():
    """The thesis: a virtual (x_v, y_v, z_v) is the real (z_v, x_v, y_v) (y_v is up)."""
    assert math.hypot(*Q_REAL_FROM_VIRTUAL) == pytest.approx(1.0)
    for v in RNG.uniform(-3, 3, (20, 3)):
        assert rotate(Q_REAL_FROM_VIRTUAL, v) == pytest.approx((v[2], v[0], v[1]))


def test_4_38_gives_the_mapped_position_inside_the_scene_and_4_40_bounds_it():
    teleop = Teleoperation(SCENE)
    position, _, outside = teleop.setpoint((0.5, 1.0, -1.5), virtual_attitude(0.0))
    assert position == pytest.approx((-1.5, 0.5, 1.0)) and not outside
    position, _, outside = teleop.setpoint((3.0, -1.0, 0.0), virtual_attitude(0.0))
    assert outside and position == pytest.approx((0.0, 2.0, 0.0))  # x_v 3 -> 2, y_v -1 -> 0
    box = teleop.real_box()
    assert (box.low, box.high) == ((-2.0, -2.0, 0.0), (2.0, 2.0, 2.5))


@pytest.mark.parametrize('heading', [-3.0, -1.2, 0.0, 0.4, 2.9])
def test_the_heading_of_the_virtual_drone_is_flown_as_the_real_heading(heading):
    """A turn of the virtual drone about its up axis y_v maps onto a turn about the real z by
    the same angle ((4.34): only psi_d is imposed)."""
    q_v = virtual_attitude(heading)
    assert q_v[1] == pytest.approx(0.0) and q_v[3] == pytest.approx(0.0)  # about y_v only
    _, yaw, _ = Teleoperation(SCENE).setpoint((0.0, 1.0, 0.0), q_v)
    assert yaw == pytest.approx(heading)


def test_4_39_corrected_shows_the_real_drone_to_the_operator():
    """The phantom of a real drone that flies the mapped virtual drone is the virtual drone
    (position and attitude); as printed, (4.39) maps xi_v and q_v, the virtual drone itself,
    and would stay put however the real drone moves."""
    teleop = Teleoperation(SCENE)
    for _ in range(10):
        virtual = tuple(RNG.uniform((-1.5, 0.5, -1.5), (1.5, 2.0, 1.5)))
        q_v = virtual_attitude(RNG.uniform(-math.pi, math.pi))
        real, _, _ = teleop.setpoint(virtual, q_v)
        q_real = quaternion_multiply(quaternion_multiply(Q_REAL_FROM_VIRTUAL, q_v),
                                     conjugate(Q_REAL_FROM_VIRTUAL))
        position, attitude = teleop.phantom(real, q_real)
        assert position == pytest.approx(virtual)
        assert abs(sum(a * b for a, b in zip(attitude, q_v))) == pytest.approx(1.0)
    moved, _ = teleop.phantom((0.5, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0))
    still, _ = teleop.phantom((0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0))
    assert moved[2] - still[2] == pytest.approx(0.5)  # real x is virtual z: it follows


def test_the_scripted_operator_stops_at_each_waypoint_facing_the_target():
    operator = ScriptedOperator([(0, -1, 1, -1), (3, -1, 1, -1), (8, 0.5, 1, 0)],
                                target=(-2.5, 1.0, 0.0))
    for t, point in ((0.0, (-1, 1, -1)), (3.0, (-1, 1, -1)), (8.0, (0.5, 1, 0)),
                     (20.0, (0.5, 1, 0))):
        position, velocity, _ = operator.pose(t)
        assert position == pytest.approx(point) and velocity == pytest.approx((0, 0, 0))
    teleop = Teleoperation(SCENE)
    for t in np.linspace(0.0, 8.0, 17):
        position, velocity, attitude = operator.pose(t)
        real, yaw, _ = teleop.setpoint(position, attitude)
        assert yaw == pytest.approx(math.atan2(-2.5 - real[1], 0.0 - real[0]))
    _, halfway, _ = operator.pose(5.5)  # fastest mid-way: 1.875 x the mean speed
    assert np.linalg.norm(halfway) == pytest.approx(1.875 * math.dist((-1, 1, -1), (0.5, 1, 0))
                                                    / 5.0)


@pytest.mark.parametrize('build, named', [
    (lambda: Teleoperation(SCENE, (1.0, 0.0, 0.0, 0.5)), 'q_r<-v must be a unit quaternion'),
    (lambda: ScriptedOperator([(1, 0, 0, 0)], (0, 0, 0)), 'must start at 0 and increase'),
    (lambda: ScriptedOperator([(0, 0, 0)], (0, 0, 0)), 'rows of t, x_v, y_v, z_v'),
    (lambda: ScriptedOperator([(0, 0, 0, 0)], (0, math.nan, 0)), 'the target is'),
])
def test_bad_mappings_and_scripts_are_refused(build, named):
    with pytest.raises(ValueError) as error:
        build()
    assert named in str(error.value)


def test_keys_move_the_virtual_drone_in_real_terms_and_the_scene_bounds_it():
    from qt_planner.dream import KeyboardOperator
    teleop = Teleoperation(SCENE)
    keys = KeyboardOperator(teleop, start=(0.0, 0.0, 1.0), step=0.5)
    assert keys.press('w') and keys.press('a') and keys.press('r') and not keys.press('z')
    position, attitude = keys.pose()
    real, heading, _ = teleop.setpoint(position, attitude)
    assert real == pytest.approx((0.5, 0.5, 1.5)) and heading == pytest.approx(0.0)
    keys.press('q')
    assert teleop.setpoint(*keys.pose())[1] == pytest.approx(math.radians(10.0))
    for _ in range(10):
        keys.press('r')
    assert teleop.setpoint(*keys.pose())[0][2] == pytest.approx(2.5)  # the scene's top

"""qt_common.camera: the downward camera's ray met with the target plane (IBVS, target estimate)."""
import math
import random

import numpy as np
import pytest

from qt_common.camera import DownwardCamera
from qt_common.conventions import quaternion_from_euler, quaternion_multiply
from qt_common.state import VehicleState
from qt_sim.camera import AgvModel, CameraModel, R_BODY_OPTICAL

PLANT = CameraModel()
HEIGHT = AgvModel().top_height
EXACT = DownwardCamera((PLANT.fx, PLANT.fy))  # the defaults round fx to 256.05 px


def test_the_defaults_are_the_plants_camera_and_the_agvs_top():
    camera = DownwardCamera()
    assert camera.focal_length == pytest.approx((PLANT.fx, PLANT.fy), abs=5e-3)
    assert camera.principal_point == (PLANT.cx, PLANT.cy)
    assert np.array(camera.rotation_body_camera) == pytest.approx(R_BODY_OPTICAL)
    assert camera.offset == pytest.approx(tuple(PLANT.offset_body))
    assert camera.target_height == HEIGHT


def _random_state(rng, stamp=0):
    attitude = quaternion_from_euler(rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4),
                                     rng.uniform(-math.pi, math.pi))
    return VehicleState(stamp, (rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(0.8, 3.0)),
                        tuple(rng.uniform(-1, 1) for _ in range(3)), attitude,
                        tuple(rng.uniform(-2, 2) for _ in range(3)))


def _advance(state, dt):
    """The state dt later: constant velocity and body rates (first order in the attitude)."""
    p, q, r = state.angular_velocity
    turn = quaternion_multiply(state.quaternion, (1.0, 0.5 * p * dt, 0.5 * q * dt, 0.5 * r * dt))
    norm = math.sqrt(sum(c * c for c in turn))
    return VehicleState(state.stamp, tuple(x + v * dt for x, v in zip(state.position,
                                                                       state.velocity)),
                        state.velocity, tuple(c / norm for c in turn), state.angular_velocity)


def test_the_point_seen_at_a_pixel_is_where_the_plant_projected_it_for_tilted_vehicles():
    """Given a point on the plane seen by a tilted, turned vehicle (the plant's projection),
    the ray met with the plane gives the point back."""
    rng = random.Random(4)
    camera = EXACT
    for _ in range(200):
        state = _random_state(rng)
        point = np.array([state.position[0] + rng.uniform(-0.5, 0.5),
                          state.position[1] + rng.uniform(-0.5, 0.5), HEIGHT])
        pixels, in_front = PLANT.project(point[None, :], state.position, state.quaternion)
        assert in_front[0]
        (dx, dy), _ = camera.point_on_plane(state, pixels[0], (0.0, 0.0))
        assert (state.position[0] + dx, state.position[1] + dy) == pytest.approx(
            tuple(point[:2]), abs=1e-9)


def test_the_rate_of_a_still_point_is_minus_the_vehicles_velocity():
    """Given a still point seen by a moving, rotating vehicle, the image rates (finite
    differences of the plant's projection) give d' = -v_xy: the vehicle's own rotation is not
    read as motion of the point."""
    rng = random.Random(5)
    camera = EXACT
    dt = 1e-6
    for _ in range(100):
        state = _random_state(rng)
        point = np.array([[state.position[0] + rng.uniform(-0.4, 0.4),
                           state.position[1] + rng.uniform(-0.4, 0.4), HEIGHT]])
        before, _ = PLANT.project(point, state.position, state.quaternion)
        later = _advance(state, dt)
        after, _ = PLANT.project(point, later.position, later.quaternion)
        rate = (after[0] - before[0]) / dt
        _, (ddx, ddy) = camera.point_on_plane(state, before[0], rate)
        assert (ddx, ddy) == pytest.approx(tuple(-v for v in state.velocity[:2]), abs=2e-3)


def test_the_level_form_agrees_with_the_full_one_when_level_and_not_rotating():
    camera = DownwardCamera()
    state = VehicleState(0, (0.3, -0.2, 1.5), (0.2, 0.1, -0.1),
                         quaternion_from_euler(0.0, 0.0, 0.7), (0.0, 0.0, 0.0))
    full = camera.point_on_plane(state, (200.0, 90.0), (12.0, -7.0))
    level = camera.point_on_plane(state, (200.0, 90.0), (12.0, -7.0),
                                  attitude_compensation=False)
    assert np.array(level) == pytest.approx(np.array(full), abs=1e-12)


def test_no_point_when_the_lens_is_not_above_the_plane_or_the_ray_points_up():
    camera = DownwardCamera()
    on_floor = VehicleState(0, (0.0, 0.0, 0.05), (0.0,) * 3, (1.0, 0.0, 0.0, 0.0), (0.0,) * 3)
    assert camera.point_on_plane(on_floor, (160.0, 120.0), (0.0, 0.0)) is None
    upside_down = on_floor._replace(position=(0.0, 0.0, 2.0),
                                    quaternion=quaternion_from_euler(math.pi, 0.0, 0.0))
    assert camera.point_on_plane(upside_down, (160.0, 120.0), (0.0, 0.0)) is None


@pytest.mark.parametrize('fields, named', [
    (dict(focal_length=(0.0, 256.0)), 'focal'),
    (dict(principal_point=(math.nan, 1.0)), 'principal'),
    (dict(rotation_body_camera=((1, 0, 0), (0, 1, 0), (0, 1, 1))), 'rotation'),
    (dict(offset=(0.0, 0.0)), 'offset'),
    (dict(target_height=math.inf), 'target_height'),
])
def test_a_camera_that_is_not_one_is_refused_by_name(fields, named):
    with pytest.raises(ValueError, match=named):
        DownwardCamera(**fields)

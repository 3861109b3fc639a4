"""qt_planner.target_estimate: the ground target in the world from the camera's tracks."""
import math
import random

import numpy as np
import pytest

from qt_common.camera import DownwardCamera, ImageTrack
from qt_common.conventions import quaternion_from_euler
from qt_common.state import VehicleState
from qt_planner.target_estimate import TargetEstimateParams, TargetEstimator, TurningTarget
from qt_sim.camera import CameraModel

PLANT = CameraModel()
CAMERA = DownwardCamera((PLANT.fx, PLANT.fy))
RADIUS, SPEED = 1.5, 0.5       # [m], [m/s]: the AGV on a circle about the origin
OMEGA = SPEED / RADIUS          # [rad/s]
FRAME = 1.0 / 30.0              # [s]


def agv(t):
    """The AGV's top (x, y, z) and velocity at t on the circle, counter-clockwise."""
    a = OMEGA * t
    return (np.array([RADIUS * math.cos(a), RADIUS * math.sin(a), CAMERA.target_height]),
            np.array([-SPEED * math.sin(a), SPEED * math.cos(a)]))


def vehicle(t, rng):
    """A vehicle 1.4 m above the AGV, 10-20 cm off it, slightly tilted and turning."""
    point, velocity = agv(t - 0.3)
    attitude = quaternion_from_euler(0.05 * math.sin(3 * t), -0.04 * math.cos(2 * t), 0.3 * t)
    return VehicleState(round(t * 1e9), (point[0] + 0.1, point[1] - 0.05, 1.5),
                        (velocity[0], velocity[1], 0.0), attitude,
                        (0.15 * math.cos(3 * t), 0.08 * math.sin(2 * t), 0.3))


def track(t, state, rng, noise=0.7):
    """The raw centroid as the tracker gives it (pixel noise ``noise`` px); the filtered
    centroid and its rates, which the estimate does not use, are garbage."""
    pixel, _ = PLANT.project(agv(t)[0][None, :], state.position, state.quaternion)
    return ImageTrack(state.stamp, True, -1.0, -1.0, 500.0, 500.0,
                      pixel[0][0] + rng.gauss(0, noise), pixel[0][1] + rng.gauss(0, noise))


def fly(estimator, seconds, rng, start=0.0):
    t = start
    while t < start + seconds:
        state = vehicle(t, rng)
        estimator.update(state, track(t, state, rng))
        t += FRAME
    return t


def test_a_coordinated_turn_keeps_speed_and_runs_on_a_circle():
    target = TurningTarget(2.0, (1.0, 0.0), (0.0, 0.5), math.pi / 2, OMEGA, 1.5)
    for t in np.linspace(2.0, 14.0, 25):
        point = target.at(t)
        assert math.hypot(*point.velocity[:2]) == pytest.approx(0.5)
        assert math.hypot(point.position[0] - 1.0 + RADIUS, point.position[1]) == \
            pytest.approx(RADIUS)
        assert point.position[2] == 1.5 and point.yaw_rate == OMEGA
        h = 1e-6  # the velocity is the position's rate, the acceleration the velocity's
        ahead = target.at(t + h)
        assert np.subtract(ahead.position, point.position) / h == pytest.approx(
            point.velocity, abs=1e-5)
        assert np.subtract(ahead.velocity, point.velocity) / h == pytest.approx(
            point.acceleration, abs=1e-5)
    straight = TurningTarget(0.0, (0.0, 0.0), (0.3, 0.4), 0.9, 0.0, 0.0).at(2.0)
    assert straight.position == pytest.approx((0.6, 0.8, 0.0))
    nearly = TurningTarget(0.0, (0.0, 0.0), (0.3, 0.4), 0.9, 1e-7, 0.0).at(2.0)
    assert nearly.position == pytest.approx(straight.position, abs=1e-6)


def test_the_estimate_of_a_target_on_a_circle_finds_its_position_heading_and_turn():
    """Given 4 s of noisy tracks of the AGV on a 1.5 m circle at 0.5 m/s, seen by a tilted,
    turning vehicle, the estimate is within 2 cm, its heading within 3 deg, its turn rate
    within 15 %, and its 1 s prediction lands 3x closer than a constant velocity's."""
    rng = random.Random(3)
    estimator = TargetEstimator(CAMERA)
    assert estimator.prediction(0) is None and not estimator.acquired
    t = fly(estimator, 4.0, rng)
    last = estimator.stamp * 1e-9
    truth, velocity = agv(last)
    assert tuple(estimator.x[:, 0]) == pytest.approx(tuple(truth[:2]), abs=0.02)
    heading = math.atan2(velocity[1], velocity[0])
    assert abs(math.remainder(estimator.heading - heading, 2 * math.pi)) < math.radians(3)
    assert estimator.turn_rate() == pytest.approx(OMEGA, rel=0.15)
    ahead = estimator.prediction(round(last * 1e9), (0.0, 0.0, 1.4)).at(last + 1.0)
    straight = truth[:2] + velocity * 1.0
    future = agv(last + 1.0)[0][:2]
    assert np.linalg.norm(np.subtract(ahead.position[:2], future)) < \
        np.linalg.norm(straight - future) / 3
    assert ahead.position[2] == pytest.approx(1.5) and t > 4.0


def test_a_target_lost_for_longer_than_the_coast_time_is_predicted_standing():
    rng = random.Random(4)
    params = TargetEstimateParams(coast_time=0.5)
    estimator = TargetEstimator(CAMERA, params)
    fly(estimator, 2.0, rng)
    last = estimator.stamp
    coasting = estimator.prediction(last + round(0.3e9))
    assert math.hypot(*coasting.at(last * 1e-9 + 0.3).velocity[:2]) == pytest.approx(
        SPEED, rel=0.1)
    lost = ImageTrack(last + round(0.2e9), False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert estimator.update(vehicle(2.2, rng), lost) is False
    standing = estimator.prediction(last + round(2e9))
    end = coasting.at(last * 1e-9 + 0.5)
    assert standing.at(last * 1e-9 + 2.0).position == pytest.approx(end.position)
    assert standing.at(last * 1e-9 + 9.0).velocity == (0.0, 0.0, 0.0)
    # seen again after the coast: started afresh from the measurement
    fly(estimator, FRAME / 2, rng, start=5.0)
    assert tuple(estimator.x[:, 2]) == (0.0, 0.0)
    assert tuple(estimator.x[:, 0]) == pytest.approx(tuple(agv(5.0)[0][:2]), abs=0.02)


def test_a_track_whose_ray_misses_the_plane_is_no_measurement():
    estimator = TargetEstimator(CAMERA)
    upside_down = VehicleState(0, (0.0, 0.0, 1.5), (0.0,) * 3,
                               quaternion_from_euler(math.pi, 0.0, 0.0), (0.0,) * 3)
    assert not estimator.update(upside_down, ImageTrack(0, True, 0, 0, 0, 0, 160.0, 120.0))
    level = upside_down._replace(quaternion=(1.0, 0.0, 0.0, 0.0))
    assert not estimator.update(level, ImageTrack(0, True, 160.0, 120.0, 0, 0, math.nan, 120.0))
    assert not estimator.update(level._replace(position=(math.nan, 0.0, 1.5)),
                                ImageTrack(0, True, 0, 0, 0, 0, 160.0, 120.0))
    assert not estimator.acquired


def test_a_false_detection_far_from_the_prediction_is_refused_and_many_restart_the_filter():
    rng = random.Random(6)
    params = TargetEstimateParams(max_refused=3)
    estimator = TargetEstimator(CAMERA, params)
    t = fly(estimator, 2.0, rng)
    before = estimator.x.copy()
    state = vehicle(t, rng)
    wrong = ImageTrack(state.stamp, True, 0, 0, 0, 0, 10.0, 10.0)  # a corner of the image
    assert estimator.update(state, wrong) is False and estimator.refused == 1
    assert np.array_equal(estimator.x, before)
    for k in (1, 2):
        state = vehicle(t + k * FRAME, rng)
        wrong = wrong._replace(stamp=state.stamp)
        assert estimator.update(state, wrong) is (k == 2)
    assert estimator.refused == 0 and tuple(estimator.x[:, 1]) == (0.0, 0.0)


def test_a_still_target_first_seen_from_a_moving_vehicle_is_still():
    """Given the vehicle flying at 0.8 m/s toward the robot standing still, the estimate's
    speed stays below min_speed and the heading is the initial one."""
    estimator = TargetEstimator(CAMERA, heading=0.4)
    rng = random.Random(7)
    point = np.array([[0.0, -1.5, CAMERA.target_height]])
    for k in range(30):
        t = k * FRAME
        state = VehicleState(round(t * 1e9), (0.0, -1.2 - 0.8 * t, 1.2), (0.0, -0.8, 0.3),
                             quaternion_from_euler(0.1, 0.0, 0.0), (0.0, 0.0, 0.0))
        pixel, _ = PLANT.project(point, state.position, state.quaternion)
        estimator.update(state, ImageTrack(state.stamp, True, 0, 0, 0, 0,
                                           pixel[0][0] + rng.gauss(0, 0.7),
                                           pixel[0][1] + rng.gauss(0, 0.7)))
    assert estimator.detections == 30
    assert math.hypot(*estimator.x[:, 1]) < 0.1 and estimator.heading == 0.4


@pytest.mark.parametrize('name', ['position_noise', 'jerk_noise', 'coast_time', 'gate'])
def test_a_noise_model_that_is_not_one_is_refused_by_name(name):
    with pytest.raises(ValueError, match=name):
        TargetEstimateParams(**{name: 0.0})
    with pytest.raises(ValueError, match=name):
        TargetEstimateParams(**{name: math.nan})

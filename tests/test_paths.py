"""Reference paths (qt_planner.paths): derivatives, start, heading and bad configurations."""
import math

import numpy as np
import pytest

from qt_planner.paths import Circle, Helix, VerticalHelix, path_from_config

PATHS = {
    'circle': dict(kind='circle', center=[0.5, -0.2, 1.2], radius=1.0, omega=1.0,
                   phase=0.3, yaw='tangent', start=4.0),
    'circle_cw': dict(kind='circle', center=[0.0, 0.0, 1.0], radius=0.5, omega=-2.0,
                      yaw=0.4, start=0.0),
    'helix': dict(kind='helix', origin=[-1.0, 1.0, 2.0], radius=0.5, omega=0.5, speed=0.1,
                  start=6.0),
    'vertical_helix': dict(kind='vertical_helix', center=[1.5, 0.0], radius=1.5, omega=0.3,
                           phase=math.pi, heights=[[0, 0.5], [20, 2.0], [40, 0.5]],
                           start=5.0),
}


@pytest.mark.parametrize('name', sorted(PATHS))
def test_velocity_acceleration_and_jerk_are_the_derivatives_of_the_position(name):
    """Central differences of position, velocity and acceleration match the analytic
    derivatives (away from the corners of the height profile, where the velocity steps)."""
    path = path_from_config(PATHS[name])
    h = 1e-5
    for t in path.start + np.array([0.3, 2.1, 7.7, 13.0, 31.0]):
        point = path.at(t)
        ahead, behind = path.at(t + h), path.at(t - h)
        velocity = (np.subtract(ahead.position, behind.position)) / (2 * h)
        acceleration = (np.subtract(ahead.velocity, behind.velocity)) / (2 * h)
        jerk = (np.subtract(ahead.acceleration, behind.acceleration)) / (2 * h)
        assert np.allclose(velocity, point.velocity, atol=1e-6)
        assert np.allclose(acceleration, point.acceleration, atol=1e-5)
        assert np.allclose(jerk, point.jerk, atol=1e-4)
        assert (ahead.yaw - behind.yaw) / (2 * h) == pytest.approx(point.yaw_rate, abs=1e-6)


@pytest.mark.parametrize('name', sorted(PATHS))
def test_before_its_start_a_path_holds_its_first_point_at_rest(name):
    path = path_from_config(PATHS[name])
    first = path.at(path.start)
    for t in (0.0, path.start - 1e-3):
        if t < path.start:
            held = path.at(t)
            assert held.position == first.position and held.yaw == first.yaw
            assert held.velocity == held.acceleration == held.jerk == (0.0, 0.0, 0.0)
            assert held.yaw_rate == 0.0


def test_helix_starts_at_its_origin_and_is_the_thesis_helix():
    """x = t, y = a sin t, z = a cos t, shifted so that p(start) = origin."""
    helix = Helix((-1.0, 1.0, 2.0), radius=0.5, start=6.0)
    assert helix.at(6.0).position == pytest.approx((-1.0, 1.0, 2.0))
    for tau in (0.7, 3.0, 10.0):
        x, y, z = helix.at(6.0 + tau).position
        assert (x + 1.0, y - 1.0, z - 2.0 + 0.5) == pytest.approx(
            (tau, 0.5 * math.sin(tau), 0.5 * math.cos(tau)))


def test_tangent_heading_points_along_the_velocity_and_grows_past_one_turn():
    circle = Circle((0.0, 0.0, 1.2), radius=1.0, omega=1.0, yaw='tangent')
    for t in np.linspace(0.0, 15.0, 40):
        point = circle.at(t)
        heading = (math.cos(point.yaw), math.sin(point.yaw))
        speed = math.hypot(*point.velocity[:2])
        assert heading == pytest.approx((point.velocity[0] / speed, point.velocity[1] / speed))
    assert circle.at(15.0).yaw - circle.at(0.0).yaw == pytest.approx(15.0)  # unwrapped


def test_vertical_helix_climbs_then_descends_on_its_profile():
    path = VerticalHelix((0.0, 0.0), 1.0, 0.5, [[0, 0.5], [10, 1.5], [20, 0.5]])
    assert [path.at(t).position[2] for t in (0, 5, 10, 15, 20, 30)] == pytest.approx(
        [0.5, 1.0, 1.5, 1.0, 0.5, 0.5])
    assert path.at(5).velocity[2] == pytest.approx(0.1)
    assert path.at(15).velocity[2] == pytest.approx(-0.1)
    assert path.at(30).velocity[2] == 0.0


@pytest.mark.parametrize('config, words', [
    ({'kind': 'spiral'}, 'kind'),
    ('circle', 'kind'),
    (dict(kind='circle', center=[0, 0], radius=1, omega=1), 'center'),
    (dict(kind='circle', center=[0, 0, 1], radius=0, omega=1), 'radius'),
    (dict(kind='circle', center=[0, 0, 1], radius=1, omega=0), 'omega'),
    (dict(kind='circle', center=[0, 0, 1], radius=1, omega=1, start=-1), 'start'),
    (dict(kind='helix', origin=[0, 0, float('nan')], radius=1), 'origin'),
    (dict(kind='helix', origin=[0, 0, 1], radius=1, pitch=2), 'pitch'),
    (dict(kind='vertical_helix', center=[0, 0], radius=1, omega=1, heights=[[1, 0.5]]),
     'start at 0'),
    (dict(kind='vertical_helix', center=[0, 0], radius=1, omega=1,
          heights=[[0, 0.5], [0, 1.0]]), 'increase'),
])
def test_bad_configurations_are_refused_with_the_reason(config, words):
    with pytest.raises(ValueError, match=words):
        path_from_config(config)

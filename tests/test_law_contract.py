"""The law interface (qt_control.law) over every entry of the registry LAWS: a name, ``update``
giving finite outputs at hover and at a tilted, moving state, and ``start`` taking over a
flight from another law without a bump of its own making (mid-air switching, issue 20)."""
import math

import pytest

from plant_loop import state_at
from qt_common.conventions import quaternion_from_euler
from qt_common.vehicle import load_vehicle
from qt_control.law import Reference, hover_reference
from qt_control.laws import LAWS

VEHICLE = load_vehicle('ardrone2')
TILTED = dict(position=(0.3, -0.2, 1.1), velocity=(0.6, 0.4, -0.1), angles=(0.2, -0.15, 0.5),
              rates=(0.3, -0.2, 0.1), stamp=2_000_000_000)
MOVING = Reference((0.0, 0.0, 1.0), (0.5, 0.0, 0.0), (0.0, 0.5, 0.0), 0.3, 0.2)
# Laws whose q_d is a function of the state and reference alone (Euler-angle laws): no
# hemisphere to carry over, their q_d has w > 0.
MEMORYLESS = {'linear_feedback', 'linear_backstepping', 'nonlinear_backstepping',
              'nested_saturation', 'hyperbolic', 'finite_time'}


def build(name):
    law_class, gains_class = LAWS[name]
    return law_class(VEHICLE, gains=gains_class())


def finite(output):
    return all(math.isfinite(v) for v in (output.thrust, *output.torque,
                                          *output.desired_quaternion))


@pytest.mark.parametrize('name', sorted(LAWS))
def test_every_law_is_named_and_finite_at_hover_and_tilted(name):
    law = build(name)
    assert law.name == name
    hover = law.update(state_at(), hover_reference((0.0, 0.0, 1.0)))
    assert finite(hover) and hover.thrust > 0
    assert finite(law.update(state_at(**TILTED), MOVING))


@pytest.mark.parametrize('name', sorted(LAWS))
def test_every_law_takes_over_a_tilted_moving_flight(name):
    """Started mid-flight from another law's desired attitude, the first outputs are finite and
    q_d stays in that attitude's hemisphere (a sign flip of q_d is a jump for its readers)."""
    law = build(name)
    state = state_at(**TILTED)
    desired = tuple(-c for c in quaternion_from_euler(0.1, -0.1, 0.4))  # w < 0
    law.start(state, desired)
    for step in range(3):
        output = law.update(state._replace(stamp=state.stamp + step * 2_000_000), MOVING)
        assert finite(output)
        assert sum(a * b for a, b in zip(output.desired_quaternion, desired)) > 0 or \
            name in MEMORYLESS, output.desired_quaternion



def test_the_finite_time_generator_starts_from_the_vehicle_it_takes_over():
    """Started at a vehicle moving at 0.6 m/s in x, the generated trajectory starts at its
    position with its velocity, so the law does not first brake it to a stop."""
    law = build('finite_time')
    state = state_at(**TILTED)
    law.start(state, (1.0, 0.0, 0.0, 0.0))
    law.update(state, hover_reference((2.0, 0.0, 1.0)))
    (x, y), (vx, vy), _, _ = law.trajectory.sample()
    assert (x, y) == pytest.approx(state.position[:2])
    assert (vx, vy) == pytest.approx(state.velocity[:2])

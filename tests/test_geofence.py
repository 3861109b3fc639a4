"""The geofence of thesis (4.40): the core, the supervisor's landing, and a flight."""
import json

import numpy as np
import pytest

from conftest import qt_run
from qt_common.geofence import ClampedSetpoints, Geofence, excursion_message
from qt_common.vehicle import load_vehicle
from qt_observer.supervisor import (MODE_LANDING, MODE_SAFE, Supervisor, SupervisorParams)
from qt_bringup.bag_reader import read_messages, stamps
from types import SimpleNamespace

BOX = Geofence((-1.0, -1.0, 0.0), (1.5, 1.0, 2.5))


def test_clamp_is_the_nearest_point_of_the_box():
    """(4.40): a point inside is kept; one outside goes to the nearest point of the box (each
    coordinate bounded), at the distance distance_outside says."""
    assert BOX.clamp((0.5, 0.2, 1.0)) == ((0.5, 0.2, 1.0), False)
    assert BOX.clamp((3.0, -2.0, 1.0)) == ((1.5, -1.0, 1.0), True)
    assert BOX.distance_outside((1.8, 0.0, 1.0)) == pytest.approx(0.3)
    assert BOX.distance_outside((1.5, 1.0, 2.5)) == 0.0
    rng = np.random.default_rng(1)
    for point in rng.uniform(-5, 5, (200, 3)):
        clamped, outside = BOX.clamp(tuple(point))
        assert BOX.clamp(clamped) == (clamped, False)
        assert outside == (BOX.distance_outside(tuple(point)) > 0)


def test_bad_boxes_are_refused_and_empty_is_none():
    assert Geofence.from_flat([]) is None
    for bad in ([0, 0, 0, 1, 1], [1, 0, 0, 0, 1, 1], [0, 0, 0, float('nan'), 1, 1]):
        with pytest.raises(ValueError):
            Geofence.from_flat(bad)


def test_an_excursion_is_reported_once_when_it_begins_and_once_when_it_ends():
    clamped = ClampedSetpoints(BOX)
    changes = [clamped.clamp(p)[1] for p in ((0, 0, 1), (2, 0, 1), (3, 0, 1), (1, 0, 1),
                                           (1, 0, 1))]
    assert changes == [None, 'left', None, 'back', None]
    assert 'clamped to (1.5, 0.0, 1.0)' in excursion_message('left', 0, (2.0, 0.0, 1.0),
                                                             (1.5, 0.0, 1.0))


def state(x, z=1.0):
    return SimpleNamespace(position=(x, 0.0, z), velocity=(0.0, 0.0, 0.0))


NO_FAULT = SimpleNamespace(loss_of_effectiveness=(0.0,) * 4)


def test_the_supervisor_lands_a_vehicle_beyond_the_margin_keeping_its_heading():
    """Given a box and a 0.3 m margin, a vehicle 0.2 m outside stays SAFE, 0.4 m outside is
    landed from where it is, at the descent rate, in the heading-keeping landing (no
    yaw-rate mode: there is no fault)."""
    supervisor = Supervisor(load_vehicle('ardrone2'),
                            SupervisorParams(geofence=BOX, geofence_margin=0.3))
    assert supervisor.update(0.0, NO_FAULT, state(1.7)).mode == MODE_SAFE
    decision = supervisor.update(0.1, NO_FAULT, state(1.9))
    assert decision.mode == MODE_LANDING and 'geofence' in decision.reason
    assert not decision.reference.yaw_rate_mode and decision.rotor_effectiveness == (1.0,) * 4
    later = supervisor.update(1.1, NO_FAULT, state(1.9, z=0.7))
    assert later.reference.position == pytest.approx((1.9, 0.0, 0.5))


@pytest.fixture(scope='module')
def pushed_out(tmp_path_factory):
    out = tmp_path_factory.mktemp('geofence') / 'run'
    result = qt_run('geofence_push', '--out', str(out))
    assert result.returncode == 0, result.stderr[-3000:]
    return out


def test_the_reference_is_clamped_and_a_push_out_of_the_fence_lands(pushed_out):
    """Given geofence_push: the set-point 1.5 m beyond the box is flown at its edge (x = 1.5,
    logged once); the push at 5 s carries the vehicle out, the supervisor enters LANDING
    within 0.5 s, naming the geofence, and the vehicle touches down gently, heading kept."""
    messages = read_messages(pushed_out / 'bag', ['/reference', '/supervisor/state', '/odom'])
    x = np.array([m.position.x for m in messages['/reference']])
    assert x.max() == 1.5 and (x == 1.5).sum() > 1000
    log = (pushed_out / 'logs' / 'reference.log').read_text()
    assert log.count('outside the geofence') == 1
    states = messages['/supervisor/state']
    t = stamps(states)
    landing = [(s, m) for s, m in zip(t, states) if m.mode == MODE_LANDING]
    assert landing and 5.0 < landing[0][0] < 5.5 and 'geofence' in landing[0][1].reason
    summary = json.loads((pushed_out / 'summary.json').read_text())
    assert summary['modes_entered'] == ['LANDED', 'LANDING', 'SAFE']
    assert summary['max_impact_speed'] < 0.8
    odom = messages['/odom']
    yaw = [np.degrees(2 * np.arctan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w))
           for m in odom]
    assert np.abs(yaw).max() < 10.0

"""Chapter 5 disturbance scenarios in the graph: payload, rotor faults, observer on and off.

Each run is read back from its bag; "error" is the distance between the true position
(/sim/ground_truth) and the reference in force.
"""
import json

import numpy as np
import pytest

from conftest import qt_run, qt_runs
from qt_bringup.bag_reader import odometry_positions, position_errors, read_messages, read_raw
from qt_bringup.bag_reader import stamps
from qt_bringup.summary import GRID_TOPICS

EVENT = 4.5      # [s] payload or fault of the hover scenarios
RECOVERY = 3.0   # [s] after the event, the error must be back under 0.1 m


def run(tmp_path_factory, *runs):
    """[(run dir, summary)] of ``runs``, each (scenario, [--set overrides], passes), two at a
    time; ``passes``: the exit status says the scenario's success criteria passed (False:
    that they failed; None: either, a variant the scenario's criteria do not describe)."""
    outs, arguments = [], []
    for scenario, overrides, _ in runs:
        outs.append(tmp_path_factory.mktemp(scenario) / 'run')
        arguments.append((scenario, '--out', str(outs[-1]),
                          *[word for o in overrides for word in ('--set', o)]))
    results = []
    for out, result, (_, _, passes) in zip(outs, qt_runs(*arguments), runs):
        if passes is not None:
            assert (result.returncode == 0) == passes, result.stdout[-3000:]
        assert result.returncode in (0, 1), result.stderr[-3000:]
        results.append((out, json.loads((out / 'summary.json').read_text())))
    return results


def errors(out):
    messages = read_messages(out / 'bag', ['/sim/ground_truth', '/reference'])
    t, error = position_errors(messages['/sim/ground_truth'], messages['/reference'])
    return t, np.linalg.norm(error, axis=1)


@pytest.fixture(scope='module')
def hover_runs(tmp_path_factory):
    """{(scenario, observer on): (run dir, summary)} of the payload and the LoE 40 % hover."""
    keys = [(scenario, enabled) for scenario in ('ch5_mass_hover', 'ch5_loe40_hover')
            for enabled in (True, False)]
    return dict(zip(keys, run(tmp_path_factory, *[
        (scenario, [f'observer.enabled={str(enabled).lower()}'], True if enabled else None)
        for scenario, enabled in keys])))


@pytest.mark.parametrize('scenario', ['ch5_mass_hover', 'ch5_loe40_hover'])
def test_observer_recovers_the_hover_within_3_s_and_loses_less_altitude(hover_runs, scenario):
    """Given 100 g over M2 (section 5.2.2) or 40 % LoE on M1 (section 5.2.3) at 4.5 s, hovering
    at 1.5 m: with the UDE observer no crash and the error is back under 0.1 m within 3 s of
    the event; without it the altitude loss is larger (both in summary.json)."""
    (out_on, on), (_, off) = hover_runs[scenario, True], hover_runs[scenario, False]
    assert on['crashed'] is False and on['modes_entered'] == ['SAFE']
    t, error = errors(out_on)
    assert error[(t > EVENT - 1.0) & (t < EVENT)].max() < 0.02  # hovering before the event
    assert error[t >= EVENT].max() > 0.1                         # the event is felt
    assert error[t >= EVENT + RECOVERY].max() < 0.1
    lost_on = on['disturbance_response']['max_altitude_loss']
    lost_off = off['disturbance_response']['max_altitude_loss']
    assert lost_on < lost_off, (lost_on, lost_off)


def test_the_typed_message_path_gives_the_same_bytes(hover_runs, tmp_path_factory):
    """Given ch5_loe40_hover with the observer, flown again for its first 6 s (1.5 s through the
    fault) with every node on rclpy's typed messages (QT_MESSAGE_PATH=typed), then every
    lockstep topic of it holds the same bytes as the start of the same topic on the codecs:
    supervisor, fault estimates and compensation included, whose strings change."""
    out, _ = hover_runs['ch5_loe40_hover', True]
    typed = tmp_path_factory.mktemp('typed') / 'run'
    result = qt_run('ch5_loe40_hover', '--out', str(typed), '--set', 'observer.enabled=true',
                    '--set', 'plant.duration=6', env={'QT_MESSAGE_PATH': 'typed'})
    summary = json.loads((typed / 'summary.json').read_text())
    assert summary['problems'] == [] and summary['simulated_time'] == 6.0, result.stderr[-3000:]
    topics = [t for t in GRID_TOPICS if t not in ('/target/odom', '/camera/image_raw')]
    codec, rclpy_typed = read_raw(out / 'bag', topics), read_raw(typed / 'bag', topics)
    assert set(codec) == set(rclpy_typed) and len(codec) == len(topics)
    assert len(rclpy_typed['/motors/command']) == 6 * 500
    for topic in topics:
        assert codec[topic][:len(rclpy_typed[topic])] == rclpy_typed[topic], topic


def test_loss_of_effectiveness_is_applied_at_its_time(hover_runs):
    """Given 40 % LoE on M1 scheduled at 4.5 s, sim/status shows M1 healthy before and at 0.4
    after, the other rotors untouched."""
    out, _ = hover_runs['ch5_loe40_hover', False]
    statuses = read_messages(out / 'bag', ['/sim/status'])['/sim/status']
    t = stamps(statuses)
    loe = np.array([m.rotor_loss_of_effectiveness for m in statuses])
    assert np.all(loe[t < EVENT] == 0.0)
    assert np.allclose(loe[t >= EVENT], [0.4, 0.0, 0.0, 0.0])


def test_linear_feedback_alone_degrades_as_the_thesis_describes(hover_runs):
    """Given hover at 1.5 m with the plain linear feedback (5.3) (observer switched off), when
    M1 loses 40 %, then the altitude drops (the thesis: down to 0.2 m in flight) and the
    attitude degrades; the summary reports it and the bag shows it."""
    out, summary = hover_runs['ch5_loe40_hover', False]
    response = summary['disturbance_response']
    assert summary['crashed'] is False
    assert response['max_altitude_loss'] > 0.2
    assert response['max_tilt_deg_before'] < 1.0 < 10.0 < response['max_tilt_deg_after']
    odometry = read_messages(out / 'bag', ['/odom'])['/odom']
    t, position = odometry_positions(odometry)
    hover = position[(t > EVENT - 1.0) & (t < EVENT), 2]
    assert np.abs(hover - 1.5).max() < 0.02  # it hovered well before the fault
    assert position[t > EVENT, 2].min() < 1.5 - 0.2


@pytest.fixture(scope='module')
def transit(tmp_path_factory):
    ((out, summary),) = run(tmp_path_factory, ('ch5_loe30_transit', [], True))
    faults = read_messages(out / 'bag', ['/observer/rotor_faults'])['/observer/rotor_faults']
    return out, summary, faults


def test_transit_reaches_its_goal_through_a_30_percent_fault(transit):
    """Given the section 5.3.1 flight from (-2, 0, 0) to (3, 0, 2) with 30 % LoE on M1 at
    6.5 s and the UDE observer: no crash, and the vehicle ends within 0.2 m of (3, 0, 2)."""
    out, summary, _ = transit
    assert summary['crashed'] is False
    truth = read_messages(out / 'bag', ['/sim/ground_truth'])['/sim/ground_truth']
    t, position = odometry_positions(truth)
    assert position[0] == pytest.approx((-2.0, 0.0, 0.0), abs=1e-3)
    assert np.linalg.norm(position[-1] - (3.0, 0.0, 2.0)) < 0.2


def test_fault_observer_names_m1_within_half_a_second_and_estimates_its_loss(transit):
    """The rotor-fault observer (5.13)-(5.15) names no rotor before the fault, M1 within 0.5 s
    of it, and its LoE estimate of M1 settles within 10 points of the true 30 %."""
    _, _, faults = transit
    t = stamps(faults)
    named = np.array([m.faulty_rotor for m in faults])
    loe = np.array([m.loss_of_effectiveness for m in faults])
    fault = 6.5
    assert np.all(named[t < fault] == 0)
    first = t[(t >= fault) & (named == 1)].min()
    assert first - fault < 0.5
    assert np.all(named[t >= first + 0.5] == 1)
    settled = loe[t >= fault + 2.0]
    assert np.abs(settled[:, 0] - 0.3).max() < 0.10
    assert np.abs(settled[:, 1:]).max() < 0.10


# ---------------------------------------------------------------- critical faults: E_M
def tilt_degrees(odometry):
    """Angle [deg] between body z and world z of each odometry message."""
    q = np.array([(m.pose.pose.orientation.x, m.pose.pose.orientation.y)
                  for m in odometry])
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * (q ** 2).sum(axis=1), -1.0, 1.0)))


def touchdown(out):
    """(time [s], tilt [deg] over the last 0.2 s before it, position) of the first contact."""
    truth = read_messages(out / 'bag', ['/sim/ground_truth'])['/sim/ground_truth']
    t, position = odometry_positions(truth)
    tilt = tilt_degrees(truth)
    first = np.flatnonzero(position[:, 2] <= 1e-3)[0]
    before = (t > t[first] - 0.2) & (t <= t[first])
    return t[first], tilt[before].max(), position[first]


def modes(out):
    """(stamps [s], mode numbers) of supervisor/state."""
    states = read_messages(out / 'bag', ['/supervisor/state'])['/supervisor/state']
    return stamps(states), np.array([m.mode for m in states])


@pytest.fixture(scope='module')
def emergency_runs(tmp_path_factory):
    """{name: (run dir, summary)}: the 60 % fault with the architecture, with clip instead of
    its QP and with the plain linear feedback, and the 50 % fault with its safe zone."""
    runs = {
        'loe60': ('ch5_loe60_emergency', [], True),
        'loe60_clip': ('ch5_loe60_emergency', ['allocator.mode=clip'], None),
        # the failure side: states "no crash" with expect: fail, so it passes by crashing
        'loe60_plain': ('ch5_loe60_emergency_plain', [], True),
        'loe50': ('ch5_loe50_safe_zone', [], True),
    }
    return dict(zip(runs, run(tmp_path_factory, *runs.values())))


def test_critical_fault_enters_the_emergency_mode_within_half_a_second(emergency_runs):
    """Given 60 % LoE on M1 at 4.5 s, hovering at 2 m: SAFE before the fault, EMERGENCY
    within 0.5 s of it, then LANDING and LANDED, in that order (section 5.3's procedure)."""
    t, mode = modes(emergency_runs['loe60'][0])
    assert np.all(mode[t < EVENT] == 0)
    entry = t[mode == 1].min()
    assert EVENT < entry < EVENT + 0.5
    order = [m for i, m in enumerate(mode) if i == 0 or m != mode[i - 1]]
    assert order == [0, 1, 3, 4]
    # Spinning, only the thrust part of u_zeta is fed back; the law is the spinning one.
    bag = emergency_runs['loe60'][0] / 'bag'
    messages = read_messages(bag, ['/control/compensation', '/control/nominal'])
    spinning = (t >= entry + 0.01) & (mode != 4)
    assert len(messages['/control/compensation']) == len(messages['/control/nominal']) == len(t)
    compensation = [m for m, s in zip(messages['/control/compensation'], spinning) if s]
    assert any(m.thrust != 0.0 for m in compensation)
    assert all((m.torque.x, m.torque.y, m.torque.z) == (0.0, 0.0, 0.0) for m in compensation)
    laws = {m.law for m, s in zip(messages['/control/nominal'], spinning) if s}
    assert laws == {'thrust_direction'}


@pytest.mark.parametrize('name', ['loe60', 'loe50'])
def test_emergency_landing_touches_down_slowly_and_level(emergency_runs, name):
    """The emergency landing ends on the ground without a crash: vertical speed at impact
    under 1 m/s and tilt under 30 deg in the last 0.2 s before the touchdown."""
    out, summary = emergency_runs[name]
    assert summary['crashed'] is False
    assert summary['max_impact_speed'] < 1.0
    _, tilt, _ = touchdown(out)
    assert tilt < 30.0
    _, mode = modes(out)
    assert mode[-1] == 4  # LANDED


def test_safe_zone_is_reached_before_landing(emergency_runs):
    """Given 50 % LoE on M1 and the safe zone (2, 0, 2): SAFE_ZONE is entered, and the
    vehicle touches down within 0.2 m of (2, 0)."""
    out, _ = emergency_runs['loe50']
    _, mode = modes(out)
    assert 2 in mode
    _, _, position = touchdown(out)
    assert np.hypot(position[0] - 2.0, position[1]) < 0.2


def test_plain_linear_feedback_crashes_on_the_critical_fault(emergency_runs):
    """Given the same 60 % fault with the plain linear feedback (no observer, no supervisor):
    the vehicle crashes (Figure 5.34's dotted line), and the bag records it."""
    out, summary = emergency_runs['loe60_plain']
    assert summary['crashed'] is True
    assert summary['modes_entered'] == ['SAFE']
    statuses = read_messages(out / 'bag', ['/sim/status'])['/sim/status']
    assert statuses[-1].crashed and statuses[-1].crash_reason


def test_clip_allocation_loses_the_emergency_landing(emergency_runs):
    """Section 5.4's point, on section 5.3's emergency: the same 60 % fault allocated with clip
    (no QP under the motor bounds, yaw not given up: the yaw request saturates the motors and
    takes roll and pitch with it) touches down within 2.5 s of the fault, more than 30 deg
    tilted and more than 2 m away (measured: 1.6 s, 46 deg, 4.6 m); wrench_qp lands later than
    4 s after it, tilted less than 10 deg, within 0.6 m (measured: 4.7 s, 4 deg, 0.41 m)."""
    t_clip, tilt_clip, at_clip = touchdown(emergency_runs['loe60_clip'][0])
    t_qp, tilt_qp, at_qp = touchdown(emergency_runs['loe60'][0])
    assert t_clip - EVENT < 2.5 < 4.0 < t_qp - EVENT
    assert tilt_clip > 30.0 > 10.0 > tilt_qp
    assert np.hypot(*at_clip[:2]) > 2.0 > 0.6 > np.hypot(*at_qp[:2])

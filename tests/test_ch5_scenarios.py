"""Chapter 5 disturbance scenarios in the graph: payload, rotor faults, observer on and off.

Each run is read back from its bag; "error" is the distance between the true position
(/sim/ground_truth) and the reference in force.
"""
import json

import numpy as np
import pytest

from conftest import qt_run
from qt_bringup.bag_reader import odometry_positions, position_errors, read_messages, stamps

EVENT = 4.5      # [s] payload or fault of the hover scenarios
RECOVERY = 3.0   # [s] after the event, the error must be back under 0.1 m


def run(tmp_path_factory, scenario, *overrides):
    out = tmp_path_factory.mktemp(scenario) / 'run'
    arguments = ['--out', str(out)]
    for override in overrides:
        arguments += ['--set', override]
    result = qt_run(scenario, *arguments)
    assert result.returncode == 0, result.stderr[-3000:]
    return out, json.loads((out / 'summary.json').read_text())


def errors(out):
    messages = read_messages(out / 'bag', ['/sim/ground_truth', '/reference'])
    t, error = position_errors(messages['/sim/ground_truth'], messages['/reference'])
    return t, np.linalg.norm(error, axis=1)


@pytest.fixture(scope='module')
def hover_runs(tmp_path_factory):
    """{(scenario, observer on): (run dir, summary)} of the payload and the LoE 40 % hover."""
    runs = {}
    for scenario in ('ch5_mass_hover', 'ch5_loe40_hover'):
        for enabled in (True, False):
            runs[scenario, enabled] = run(tmp_path_factory, scenario,
                                          f'observer.enabled={str(enabled).lower()}')
    return runs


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
    out, summary = run(tmp_path_factory, 'ch5_loe30_transit')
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

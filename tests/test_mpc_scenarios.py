"""MPC replanner scenarios in the graph: section 4.1.1's helix in wind and pushes with the UDE
observer on and off (ch4_mpc_helix), and a moving target (mpc_follow_target).

Tracking errors are measured on the true state (``sim/ground_truth``: both scenarios have
motion capture) against
* the helix itself at the same time (the desired trajectory the MPC is given), and
* the reference the controller was given (``reference``). For an MPC this is the manipulated
  variable, not where the vehicle should be: it leads the vehicle by design (by about a / kp,
  0.1 m on the circle, more in wind: the planner reads the tilt that holds against the drag
  as acceleration and moves the reference downwind to cancel it), so it is reported but the
  path is the measure of following;
* the plan: each ``plan``'s predicted position 0.1 s (one replanning period) ahead against
  where the vehicle was then.
Figures measured (seed 1; docs/SCENARIOS.md) are in each test's docstring.
"""
import json

import numpy as np
import pytest

from conftest import qt_runs
from qt_bringup.bag_reader import odometry_positions, position_errors, read_messages
from qt_bringup.scenario import load_scenario
from qt_planner.paths import path_from_config

HELIX_SCENARIO = load_scenario('ch4_mpc_helix')
HELIX = path_from_config(HELIX_SCENARIO['path'])  # starts at 19 s
DURATION = HELIX_SCENARIO['duration']  # [s] 61
HOLD = (1.5, 0.0, 0.5)  # [m] the hold position of section 4.1.1, the path's first point


def run(tmp_path_factory, name, *settings):
    """The run directories of ``name`` flown with each --set of ``settings`` (None: none),
    two at a time; each must pass without a crash or a lockstep timeout."""
    outs = [tmp_path_factory.mktemp(name) / 'run' for _ in settings]
    results = qt_runs(*[(name, '--out', str(out)) + (('--set', setting) if setting else ())
                        for out, setting in zip(outs, settings)])
    for out, result in zip(outs, results):
        assert result.returncode == 0, result.stderr[-3000:]
        summary = json.loads((out / 'summary.json').read_text())
        assert summary['crashed'] is False and summary['command_timeouts'] == 0, summary
    return outs


@pytest.fixture(scope='module')
def helix_runs(tmp_path_factory):
    return dict(zip((True, False), run(tmp_path_factory, 'ch4_mpc_helix',
                                       'observer.enabled=true', 'observer.enabled=false')))


def helix_errors(out):
    """Errors on the path from its start: {name: (times, error norms)} for the helix, the
    reference and the plan's 0.1 s prediction; and the truth before the start (the hold)."""
    messages = read_messages(out / 'bag', ['/sim/ground_truth', '/reference', '/plan'])
    truth = messages['/sim/ground_truth']
    t, position = odometry_positions(truth)
    on_path = t >= HELIX.start
    path = np.array([HELIX.at(s).position for s in t[on_path]])
    errors = {'path': (t[on_path], np.linalg.norm(position[on_path] - path, axis=1))}
    t_ref, error = position_errors(truth, messages['/reference'])
    keep = t_ref >= HELIX.start
    errors['reference'] = (t_ref[keep], np.linalg.norm(error[keep], axis=1))
    plan_t, plan_error = [], []
    for plan in messages['/plan']:
        pose = plan.poses[0]  # the predicted position one replanning period ahead
        when = pose.header.stamp.sec + pose.header.stamp.nanosec * 1e-9
        i = np.searchsorted(t, when - 1e-9)
        if when >= HELIX.start and i < len(t):
            p = pose.pose.position
            plan_t.append(when)
            plan_error.append(np.linalg.norm(position[i] - (p.x, p.y, p.z)))
    errors['plan'] = (np.array(plan_t), np.array(plan_error))
    holding = (t >= 8.0) & (t < HELIX.start - 1.0)  # the 1 s horizon sees the start
    return errors, position[holding]


def rmse(errors):
    return float(np.sqrt(np.mean(errors ** 2)))


def test_helix_holds_then_follows_the_plan_through_wind_and_pushes(helix_runs):
    """Given ch4_mpc_helix (wind from 19 s, pushes at 23 and 34 s), with the observer on and
    off: no crash; before the path starts the vehicle holds (1.5, 0, 0.5) within 2 cm
    (measured 3 mm, from 8 s until the horizon reaches the start); every
    plan's prediction 0.1 s ahead is where the vehicle then is within 2 cm (measured: 6 mm at
    most, on and off), that is, the vehicle follows the plan through the disturbances; with the
    observer on it stays within 0.25 m (a sixth of the radius) of the helix from its start to
    the end (measured 0.16 m), with it off within 0.35 m (measured 0.26 m)."""
    for enabled, bound in ((True, 0.25), (False, 0.35)):
        errors, holding = helix_errors(helix_runs[enabled])
        assert np.abs(holding - HOLD).max() < 0.02, (enabled, np.abs(holding - HOLD).max())
        t, plan = errors['plan']
        assert len(plan) > 400 and plan.max() < 0.02, (enabled, plan.max())  # 10 Hz from 19 s
        t, path = errors['path']
        assert t[-1] > DURATION - 0.1 and path.max() < bound, (enabled, path.max())


def test_observer_makes_the_helix_tracking_rmse_smaller(helix_runs):
    """Same seed, wind and pushes: the RMSE from the path's start (19 s) to the end, against
    the helix and against the reference given, is smaller with the observer on than off
    (measured: helix 0.105 m on / 0.172 m off; reference 0.357 m / 0.416 m)."""
    on, _ = helix_errors(helix_runs[True])
    off, _ = helix_errors(helix_runs[False])
    figures = {name: (round(rmse(on[name][1]), 4), round(rmse(off[name][1]), 4))
               for name in ('path', 'reference', 'plan')}
    message = f'RMSE [m] (observer on, off): {figures}'
    assert figures['path'][0] < figures['path'][1], message
    assert figures['reference'][0] < figures['reference'][1], message
    print(message)


@pytest.fixture(scope='module')
def follow_run(tmp_path_factory):
    return run(tmp_path_factory, 'mpc_follow_target', None)[0]


def test_moving_target_is_kept_within_half_a_metre(follow_run):
    """Given a ground target at 1 m/s on a straight line and the replanner following it 1.5 m
    above (mpc_follow_target), after convergence (5 s; the vehicle takes off 3.6 m away) the
    horizontal distance between the vehicle and the target stays below 0.5 m and the height
    within 0.1 m of 1.5 m (measured: 0.107 m at most, the drag lag at 1 m/s; height 1.50 m)."""
    messages = read_messages(follow_run / 'bag', ['/sim/ground_truth', '/target/odom'])
    t, position = odometry_positions(messages['/sim/ground_truth'])
    t_target, target = odometry_positions(messages['/target/odom'])
    speed = np.linalg.norm(np.diff(target[:, :2], axis=0), axis=1) / np.diff(t_target)
    assert np.allclose(speed, 1.0), (speed.min(), speed.max())  # a 1 m/s line
    converged = t_target >= 5.0
    index = np.searchsorted(t, t_target[converged] - 1e-9)
    gap = np.linalg.norm(position[index, :2] - target[converged, :2], axis=1)
    assert len(gap) > 500 and gap.max() < 0.5, gap.max()  # 50 Hz from 5 s to 18 s
    assert np.abs(position[index, 2] - 1.5).max() < 0.1, np.abs(position[index, 2] - 1.5).max()
    print(f'horizontal distance after 5 s [m]: max {gap.max():.3f}, mean {gap.mean():.3f}')

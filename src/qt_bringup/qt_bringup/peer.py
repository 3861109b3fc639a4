"""``./qt bench peer_circle``: RotorPy's SE3 controller and every law of this stack on one task.

The task is the library scenario ``peer_circle`` (RotorPy's 1 m circle at 0.2 Hz on its
Hummingbird, ``rotorpy_hummingbird.yaml``). RotorPy runs in an environment of its own, created
on first use under ``.peer/`` of the project from the pinned ``tools/peer/rotorpy.lock`` (never
in the project's ``.venv``), through ``tools/peer/rotorpy_circle.py``; this stack's side is the
recorded lockstep graph, one run per law, with and without the UDE observer. Both sides: the
same circle, start at rest on its first point, no sensor noise, 5 ms motor lag, errors from 5
to 20 s. Figures and the parity notes: docs/SCENARIOS.md, "Peer comparison".
"""
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np

from qt_bringup.bag_reader import position_errors, read_messages, state_messages
from qt_bringup.bringup import Run
from qt_bringup.scenario import load_scenario
from qt_control.laws import LAWS

PEER_VERSION = 'rotorpy-3.0.0'
LOCK = os.path.join('tools', 'peer', 'rotorpy.lock')
RUNNER = os.path.join('tools', 'peer', 'rotorpy_circle.py')
SCENARIO = 'peer_circle'
WINDOW = (5.0, 20.0)  # [s] error window, both sides
PEER_RATES = (100.0, 500.0)  # [Hz] RotorPy's default control rate and the stack's
# (label, law, controller parameters): every registered law but ibvs, which flies over a target
# seen by the camera, not a path, with its preset; and the options beyond the thesis.
OUR_RUNS = tuple((name, name, {}) for name in LAWS if name != 'ibvs') + (
    ('quaternion_backstepping_rate_ff', 'quaternion_backstepping',
     {'quaternion_backstepping.rate_feed_forward': True}),
    ('linear_feedback_feed_forward', 'linear_feedback', {'linear_feedback.feed_forward': True}))
OBSERVER = {'observer': {'enabled': True, 'supervise': False},
            'allocator': {'mode': 'clip', 'use_observer': True}}


def project_root():
    root = os.environ.get('QT_ROOT')
    if not root:
        raise RuntimeError('QT_ROOT is not set (run through ./qt bench)')
    return root


def peer_python(root):
    """The peer environment's interpreter, created or brought up to the lock file first."""
    lock = os.path.join(root, LOCK)
    with open(lock, 'rb') as stream:
        digest = hashlib.sha256(stream.read()).hexdigest()
    env_dir = os.path.join(root, '.peer', PEER_VERSION)
    python = os.path.join(env_dir, 'bin', 'python')
    marker = os.path.join(env_dir, '.installed')
    if os.path.isfile(marker):
        with open(marker, encoding='ascii') as stream:
            if stream.read().strip() == digest:
                return python
    print(f'[qt] creating the peer environment {env_dir} from {LOCK} (about 500 MB, once)',
          file=sys.stderr, flush=True)
    shutil.rmtree(env_dir, ignore_errors=True)
    subprocess.run([sys.executable, '-m', 'venv', env_dir], check=True)
    subprocess.run([python, '-m', 'pip', 'install', '--quiet', '--no-deps', '-r', lock],
                   check=True)
    with open(marker, 'w', encoding='ascii') as stream:
        stream.write(digest)
    return python


def rotorpy_circle(root, python, rate, scenario):
    """RotorPy's SE3 on the scenario's circle at ``rate`` [Hz]: rmse_m, max_error_m,
    steps_per_s."""
    path = scenario['path']
    spec = {'rate': rate, 'duration': WINDOW[1], 'window': list(WINDOW),
            'radius': path['radius'], 'frequency': path['omega'] / (2 * np.pi),
            'center': path['center']}
    done = subprocess.run([python, os.path.join(root, RUNNER), json.dumps(spec)],
                          capture_output=True, text=True, check=False)
    if done.returncode:
        raise RuntimeError(f'RotorPy at {rate:g} Hz failed ({done.returncode}):\n'
                           f'{done.stderr[-2000:]}')
    return json.loads(done.stdout.strip().splitlines()[-1])


def window_errors(bag_dir):
    """Distances [m] of the recorded state from the reference in force, within WINDOW."""
    messages = read_messages(bag_dir, ['/odom', '/sim/ground_truth', '/reference'])
    t, error = position_errors(state_messages(messages), messages.get('/reference', []))
    return np.linalg.norm(error[(t >= WINDOW[0]) & (t <= WINDOW[1])], axis=1)


def our_circle(scenario, law, parameters, observer):
    """One recorded lockstep run of ``law`` with the controller ``parameters`` (with the UDE
    when ``observer``): rmse_m, max_error_m, steps_per_s (simulated steps per wall second, START
    to finished)."""
    nodes = dict(scenario['nodes'], controller=dict(scenario['nodes']['controller'], law=law,
                                                    **parameters))
    if observer:
        nodes.update(OBSERVER)
    out = tempfile.mkdtemp(prefix=f'qt-bench-peer-{law}-')
    run = Run(dict(scenario, nodes=nodes, duration=WINDOW[1]), out)
    summary = run.execute()
    if summary['problems'] or run.flight_wall_time is None:
        raise RuntimeError(f'{law} run in {out} failed: ' + '; '.join(summary['problems']))
    errors = window_errors(os.path.join(out, 'bag'))
    shutil.rmtree(out, ignore_errors=True)
    return {'rmse_m': float(np.sqrt(np.mean(errors ** 2))), 'max_error_m': float(errors.max()),
            'steps_per_s': WINDOW[1] * scenario['control_rate'] / run.flight_wall_time,
            'crashed': bool(summary.get('crashed'))}


def bench_peer_circle():
    """RotorPy's SE3 (100 and 500 Hz) and each of our laws with and without the UDE."""
    root = project_root()
    scenario = load_scenario(SCENARIO)
    python = peer_python(root)
    result = {'unit': 'rmse_m, max_error_m: position error [m] from 5 to 20 s; steps_per_s: '
                      'control steps per wall second (ours: the whole recorded graph)',
              'scenario': SCENARIO, 'vehicle': scenario['vehicle'], 'window_s': list(WINDOW),
              'rotorpy': {f'se3_{rate:g}_hz': rotorpy_circle(root, python, rate, scenario)
                          for rate in PEER_RATES},
              'ours_500_hz': {}}
    for label, law, parameters in OUR_RUNS:
        for observer in (False, True):
            print(f'[qt] peer_circle: {label}{" + UDE" if observer else ""}', file=sys.stderr,
                  flush=True)
            result['ours_500_hz'][label + ('_ude' if observer else '')] = our_circle(
                scenario, law, parameters, observer)
    best = min(result['ours_500_hz'].items(), key=lambda item: item[1]['rmse_m'])
    peer = result['rotorpy'][f'se3_{PEER_RATES[0]:g}_hz']['rmse_m']
    result['best_of_ours'] = {'run': best[0], 'rmse_over_rotorpy_100_hz':
                              round(best[1]['rmse_m'] / peer, 3)}
    from qt_bringup.benchmarks import machine_context  # here: benchmarks imports this module
    result['context'] = machine_context()
    result['quaternion_backstepping_over_rotorpy_100_hz'] = {
        label: round(result['ours_500_hz'][label]['rmse_m'] / peer, 3)
        for label in ('quaternion_backstepping', 'quaternion_backstepping_rate_ff')}
    return result

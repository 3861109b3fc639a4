"""Fly the chapter-5 LoE and QP scenarios on the ardrone2 at several hover thrust shares h.

The vehicle identification of docs/ERRATA.md ("Vehicle") points to h = 0.60 (ardrone2_h60);
this sweep shows which of the thesis's outcomes hold at h = 0.57, 0.60 and 0.63 (only the top
rotor speed changes: w_max = sqrt(m g / (4 h k_T))), with epsilon_m 0.45 throughout. It never
changes a vehicle file: it writes a copy per h and scenario copies that name it, in --out.

  .venv/bin/python tools/hover_share_sweep.py --out /tmp/sweep [--shares 0.57 0.60 0.63]

Runs two at a time, each on its own ROS domain; writes sweep.json and prints a markdown table.
"""
import argparse
from concurrent.futures import ThreadPoolExecutor
import json
import math
import os
import subprocess
import sys

import numpy as np
import yaml

from qt_bringup.bag_reader import read_messages, stamps
from qt_bringup.criteria import mode_changes
from qt_bringup.metrics import metrics_from_messages, tracking_signals
from qt_bringup.scenario import scenario_path
from qt_common.conventions import GRAVITY
from qt_common.vehicle import VEHICLE_DIR

# epsilon_m fixed for every h: the default 1 - 1/(T/W) - 0.05 would move with h (0.35 at
# h = 0.60 sends a 40 % fault to E_M; docs/ERRATA.md, "Vehicle")
EPSILON_M = 'observer.loe_threshold=0.45'
# (label, scenario, --set overrides, the first event's time [s]: figures are taken after it)
RUNS = [
    ('loe40 observer', 'ch5_loe40_hover', [], 4.5),
    ('loe60 E_M', 'ch5_loe60_emergency', [], 4.5),
    ('loe60 plain law', 'ch5_loe60_emergency', ['observer.enabled=false',
                                                'observer.supervise=false'], 4.5),
    ('gust thesis_qp', 'ch5_gust_qp', ['allocator.mode=thesis_qp'], 6.0),
    ('gust clip', 'ch5_gust_qp', ['allocator.mode=clip'], 6.0),
    ('helix thesis_qp', 'ch5_two_rotor_helix', ['allocator.mode=thesis_qp'], 28.0),
    ('helix clip', 'ch5_two_rotor_helix', ['allocator.mode=clip'], 28.0),
]


def vehicle_at(share, directory):
    """A copy of ardrone2.yaml whose top rotor speed gives hover at ``share``; its path."""
    with open(os.path.join(VEHICLE_DIR, 'ardrone2.yaml'), encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    data['name'] = f'ardrone2_h{share:.2f}'
    data['max_rotor_speed'] = math.sqrt(data['mass'] * GRAVITY
                                        / (4 * share * data['thrust_coefficient']))
    path = os.path.join(directory, f'{data["name"]}.yaml')
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump(data, stream)
    return path


def scenario_with(name, vehicle, directory):
    with open(scenario_path(name), encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    data['vehicle'] = vehicle
    path = os.path.join(directory, f'{name}.yaml')
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump(data, stream)
    return path


def figures(out, after):
    """What the sweep tables: outcome, modes, and the response after the first event."""
    with open(os.path.join(out, 'summary.json'), encoding='utf-8') as stream:
        summary = json.load(stream)
    messages = read_messages(os.path.join(out, 'bag'),
                             ['/sim/ground_truth', '/reference', '/motors/command',
                              '/supervisor/state'])
    recorded = messages['/motors/command']
    commands = [m for m, t in zip(recorded, stamps(recorded)) if t >= after]
    saturated = sum(any(m.saturated) for m in commands)
    tracking = tracking_signals(messages)
    late = tracking['t'] >= after
    error = np.linalg.norm(tracking['error'][late, :3], axis=1)
    response = summary.get('disturbance_response', {})
    return {
        'crashed': summary['crashed'], 'crash_reason': summary['crash_reason'],
        'impact_speed': summary['max_impact_speed'],
        'modes': [f'{mode}@{t:.2f}' for t, mode in
                  mode_changes(messages.get('/supervisor/state', []))],
        'altitude_loss': response.get('max_altitude_loss'),
        'max_tilt_deg': response.get('max_tilt_deg_after'),
        'rmse_after': float(np.sqrt(np.mean(error ** 2))) if error.size else None,
        'max_error_after': float(error.max()) if error.size else None,
        'z_iae_after': metrics_from_messages(messages, after=after)['axes']['z']['iae'],
        'saturated_steps': saturated, 'steps': len(commands),
        'largest_command': max((max(m.command) for m in commands), default=None),
        'problems': summary['problems'],
    }


def fly(job):
    share, label, scenario, settings, after, out = job
    command = [sys.executable, '-m', 'qt_bringup.cli', 'run', scenario, '--out', out]
    for setting in (EPSILON_M, *settings):
        command += ['--set', setting]
    done = subprocess.run(command, capture_output=True, text=True)
    if not os.path.isfile(os.path.join(out, 'summary.json')):
        return share, label, {'error': done.stderr.strip().splitlines()[-1:]}
    return share, label, figures(out, after)


def table(results, shares):
    rows = ['| run | ' + ' | '.join(f'h = {s:.2f}' for s in shares) + ' |',
            '|---|' + '---|' * len(shares)]
    for label, *_ in RUNS:
        cells = []
        for share in shares:
            f = results[f'{share:.2f}'][label]
            if 'error' in f:
                cells.append(f'error: {f["error"]}')
                continue
            state = f'crash ({f["crash_reason"]})' if f['crashed'] else 'no crash'
            figures = [state]
            for key, text in (('altitude_loss', 'loss {:.2f} m'),
                              ('max_tilt_deg', 'tilt {:.0f} deg'),
                              ('rmse_after', 'RMSE {:.3f} m'), ('z_iae_after', 'z IAE {:.3f}')):
                if f[key] is not None:
                    figures.append(text.format(f[key]))
            figures.append(f'saturated {f["saturated_steps"]}/{f["steps"]}')
            figures.append(' '.join(f['modes']) or 'SAFE')
            cells.append(', '.join(figures))
        rows.append(f'| {label} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(rows)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', required=True)
    parser.add_argument('--shares', type=float, nargs='+', default=[0.57, 0.60, 0.63])
    args = parser.parse_args()
    jobs = []
    for share in args.shares:
        directory = os.path.join(os.path.abspath(args.out), f'h{share:.2f}')
        os.makedirs(directory, exist_ok=True)
        vehicle = vehicle_at(share, directory)
        for index, (label, scenario, settings, after) in enumerate(RUNS):
            path = scenario_with(scenario, vehicle, directory)
            jobs.append((share, label, path, settings, after,
                         os.path.join(directory, f'run{index}')))
    results = {f'{share:.2f}': {} for share in args.shares}
    with ThreadPoolExecutor(max_workers=2) as pool:
        for share, label, result in pool.map(fly, jobs):
            results[f'{share:.2f}'][label] = result
            print(f'h = {share:.2f} {label}: {result}', file=sys.stderr, flush=True)
    with open(os.path.join(args.out, 'sweep.json'), 'w', encoding='utf-8') as stream:
        json.dump(results, stream, indent=1)
    print(table(results, args.shares))


if __name__ == '__main__':
    main()

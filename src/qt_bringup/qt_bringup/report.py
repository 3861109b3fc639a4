"""``qt report``: a markdown report of one or more recorded runs, with plots.

The report holds the indices table (IAE, ISE, ITAE, ITSE, RMSE per axis; see ``metrics``), a
total-variation table of the control inputs, and PNG plots in the style of the thesis's figures
with every run overlaid: position per axis against its reference, attitude (roll, pitch, yaw from
the quaternion) and the control inputs (thrust u1, torques u2-u4). Each run also gets the
figures of :mod:`qt_bringup.report_page`, which writes the whole report again as one
self-contained HTML page.
"""
import json
import math
import os

import numpy as np
import yaml

from qt_bringup import metrics as qm

STATE_TOPICS = ['/sim/ground_truth', '/odom', '/reference', '/control/nominal',
                '/control/compensation', '/target/track']


def resolve_run(path):
    """(run directory, bag directory) of a run directory or of its ``bag/`` directory."""
    path = os.path.abspath(path)
    if os.path.isfile(os.path.join(path, 'bag', 'metadata.yaml')) or \
            os.path.isdir(os.path.join(path, 'bag')):
        return path, os.path.join(path, 'bag')
    if os.path.isfile(os.path.join(path, 'metadata.yaml')) or \
            any(name.endswith(('.mcap', '.db3')) for name in _listdir(path)):
        return os.path.dirname(path), path
    raise ValueError(f'{path} is neither a run directory nor a bag directory')


def _listdir(path):
    try:
        return os.listdir(path)
    except OSError:
        return []


def _param(run_dir, node, name):
    path = os.path.join(run_dir, 'params', f'{node}.yaml')
    try:
        with open(path, encoding='utf-8') as stream:
            data = yaml.safe_load(stream) or {}
        return data.get(node, {}).get('ros__parameters', {}).get(name)
    except (OSError, yaml.YAMLError, AttributeError):
        return None


def run_info(run_dir):
    """{'scenario', 'law', 'mode', 'observer', 'outcome'} from summary.json and params/ (None
    if absent; observer: 'on' or 'off' when an observer node ran, its ``enabled``)."""
    enabled = _param(run_dir, 'observer', 'enabled')
    info = {'scenario': None, 'law': _param(run_dir, 'controller', 'law'),
            'mode': _param(run_dir, 'allocator', 'mode'),
            'observer': None if enabled is None else ('on' if enabled else 'off'),
            'outcome': None}
    try:
        with open(os.path.join(run_dir, 'summary.json'), encoding='utf-8') as stream:
            summary = json.load(stream)
        info['scenario'] = summary.get('scenario')
        info['outcome'] = summary.get('outcome')
    except (OSError, ValueError):
        pass
    return info


def format_cell(value):
    if value is None:
        return '-'
    if isinstance(value, float):
        if not math.isfinite(value):
            return 'inf' if value > 0 else 'nan'
        return f'{value:.4g}'
    return str(value)


def markdown_table(header, rows):
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    lines += ['| ' + ' | '.join(format_cell(c) for c in row) + ' |' for row in rows]
    return lines


def _labels(runs):
    """A short distinct label per run (scenario name, else the run directory's name)."""
    labels = []
    for run in runs:
        info = run['info']
        base = info['scenario'] or os.path.basename(run['run_dir'].rstrip('/'))
        if info['observer']:
            base = f"{base}, observer {info['observer']}"
        label, n = base, 2
        while label in labels:
            label, n = f'{base} ({n})', n + 1
        labels.append(label)
    return labels


def _label_axes(axes, ylabels, title):
    """Y labels and grids of stacked time plots, the time label, the legend and the title."""
    for axis, label in zip(axes, ylabels):
        axis.set_ylabel(label)
        axis.grid(True)
    axes[-1].set_xlabel('time [s]')
    axes[0].legend(fontsize='small', loc='best')
    axes[0].set_title(title)


def _plots(runs, out_dir):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']
    files = {}

    def finish(fig, name):
        fig.tight_layout()
        path = os.path.join(out_dir, f'{name}.png')
        fig.savefig(path, dpi=100)
        plt.close(fig)
        files[name] = path

    # Position per axis against the reference (Figures 3.10, 3.15).
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    for k, run in enumerate(runs):
        tr, c = run['tracking'], colors[k % len(colors)]
        if tr is None:
            continue
        for i, name in enumerate('xyz'):
            axes[i].plot(tr['t'], tr['position'][:, i], color=c, label=run['label'])
            axes[i].plot(tr['t'], tr['reference'][:, i], color=c, linestyle='--',
                         label=f"{run['label']} reference")
    _label_axes(axes, [f'{name} [m]' for name in 'xyz'], 'Position')
    finish(fig, 'position')

    # Attitude: roll, pitch, yaw from the quaternion (Figures 3.9, 3.14).
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    for k, run in enumerate(runs):
        tr, c = run['tracking'], colors[k % len(colors)]
        if tr is None:
            continue
        for i in range(3):
            axes[i].plot(tr['t'], np.degrees(tr['attitude'][:, i]), color=c, label=run['label'])
        axes[2].plot(tr['t'], np.degrees(qm.wrap_angle(tr['reference_yaw'])), color=c,
                     linestyle='--', label=f"{run['label']} reference")
    _label_axes(axes, [f'{name} [deg]' for name in ('roll phi', 'pitch theta', 'yaw psi')],
                'Attitude')
    finish(fig, 'attitude')

    # Control inputs u1 (thrust) and u2-u4 (torques) (Figures 3.12, 3.13).
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 9))
    for k, run in enumerate(runs):
        c = colors[k % len(colors)]
        for source, style in (('nominal', '-'), ('compensation', ':')):
            if source not in run['controls']:
                continue
            t, u = run['controls'][source]
            for i in range(4):
                axes[i].plot(t, u[:, i], color=c, linestyle=style,
                             label=f"{run['label']} {source}")
    _label_axes(axes, ('u1 thrust [N]', 'u2 torque x [N m]', 'u3 torque y [N m]',
                       'u4 torque z [N m]'), 'Control inputs')
    finish(fig, 'inputs')

    # The tracked target in the image: raw centroid (4.21) and finite-difference velocity
    # against the Kalman filter's (4.22) (Figures 4.12, 4.13).
    tracked = [run for run in runs if run['tracks']]
    if tracked:
        fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 9))
        for k, run in enumerate(tracked):
            c = colors[k % len(colors)]
            t, raw, filtered, rates = run['tracks']
            raw_rates = np.gradient(raw, t, axis=0) if len(t) > 1 else np.zeros_like(raw)
            for i, name in enumerate('uv'):
                axes[i].plot(t, raw[:, i], color=c, linestyle=':', label=f"{run['label']} raw")
                axes[i].plot(t, filtered[:, i], color=c, label=f"{run['label']} Kalman")
                axes[i + 2].plot(t, raw_rates[:, i], color=c, linestyle=':',
                                 label=f"{run['label']} finite difference")
                axes[i + 2].plot(t, rates[:, i], color=c, label=f"{run['label']} Kalman")
        _label_axes(axes, ('u [px]', 'v [px]', 'u rate [px/s]', 'v rate [px/s]'),
                    'Target in the image (detected frames)')
        axes[2].legend(fontsize='small', loc='best')
        finish(fig, 'target_track')
    return files


def track_signals(messages):
    """(t [s], raw centroid, filtered centroid, filtered rate) of the detected tracks, or None."""
    tracks = [m for m in messages.get('/target/track', []) if m.detected]
    if not tracks:
        return None
    t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in tracks])
    return (t, np.array([[m.raw_u, m.raw_v] for m in tracks]),
            np.array([[m.u, m.v] for m in tracks]),
            np.array([[m.u_rate, m.v_rate] for m in tracks]))


def write_report(bags, out_dir, after=0.0):
    """Write ``out_dir/report.md`` with its PNGs, and ``out_dir/report.html`` (one
    self-contained page, :mod:`qt_bringup.report_page`), for the runs ``bags``; returns the
    paths (markdown, html).

    ``bags``: run directories or their ``bag/`` directories. Indices count samples stamped at
    or after ``after`` [s]; the plots show the whole runs.
    """
    from qt_bringup.bag_reader import read_messages
    from qt_bringup import report_page
    if not bags:
        raise ValueError('no bag given')
    runs = []
    os.makedirs(out_dir, exist_ok=True)
    for bag in bags:
        run_dir, bag_dir = resolve_run(bag)
        messages = read_messages(bag_dir, STATE_TOPICS + report_page.PAGE_TOPICS)
        runs.append({'run_dir': run_dir, 'bag_dir': bag_dir, 'info': run_info(run_dir),
                     'summary': _summary(run_dir), 'messages': messages,
                     'metrics': qm.metrics_from_messages(messages, after),
                     'tracking': qm.tracking_signals(messages),
                     'controls': qm.control_signals(messages),
                     'tracks': track_signals(messages)})
    for k, (run, label) in enumerate(zip(runs, _labels(runs))):
        run['label'] = label
        run['figures'] = report_page.run_figures(run, run.pop('messages'), out_dir,
                                                 f'run{k + 1}_')
    plots = _plots(runs, out_dir)
    tables = _tables(runs, after)

    lines = ['# Flight report']
    for title, text, header, rows in tables:
        lines += ['', f'## {title}', '', text, ''] + markdown_table(header, rows)
    lines += ['', '## Runs', '']
    for run in runs:
        outcome = run['info']['outcome']
        lines.append(f"- {run['label']}: `{run['bag_dir']}`"
                     + (f' (outcome: {outcome})' if outcome else ''))
    lines += ['', '## Plots', '']
    for name, title in PLOT_TITLES:
        if name in plots:
            lines += [f'### {title}', '', f'![{title}]({os.path.basename(plots[name])})', '']
    for run in runs:
        for name, (path, caption) in run['figures'].items():
            lines += [f"### {run['label']}: {name}", '', caption, '',
                      f'![{name}]({os.path.basename(path)})', '']
    path = os.path.join(out_dir, 'report.md')
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines) + '\n')
    page = report_page.write_page(
        runs, tables, [(plots[name], title) for name, title in PLOT_TITLES if name in plots],
        out_dir)
    return path, page


PLOT_TITLES = (('position', 'Position vs reference'), ('attitude', 'Attitude'),
               ('inputs', 'Control inputs'),
               ('target_track', 'Target in the image: raw vs Kalman'))


def _summary(run_dir):
    try:
        with open(os.path.join(run_dir, 'summary.json'), encoding='utf-8') as stream:
            return json.load(stream)
    except (OSError, ValueError):
        return None


def _tables(runs, after):
    """[(title, explanation, header, rows)]: the indices and the total variation."""
    header = ['run', 'scenario', 'law', 'mode', 'observer', 'state', 'window [s]']
    for axis in qm.AXES:
        header += [f'{axis} {index.upper()}' for index in qm.INDICES]
    rows = []
    for run in runs:
        m, info = run['metrics'], run['info']
        window = (f"{m['window'][0]:.3g}-{m['window'][1]:.3g}" if m['window'] else None)
        row = [run['label'], info['scenario'], info['law'], info['mode'], info['observer'],
               m['state_topic'], window]
        for axis in qm.AXES:
            row += [m['axes'].get(axis, {}).get(index) for index in qm.INDICES]
        rows.append(row)
    indices = ('Performance indices',
               'Errors are state minus reference (state: /sim/ground_truth, else /odom), per '
               'axis x, y, z [m] and yaw [rad]. IAE = int |e| dt, ISE = int e^2 dt, '
               'ITAE = int tau |e| dt, ITSE = int tau e^2 dt (trapezoidal rule, tau = time '
               'since the start of the window), RMSE = sqrt(mean e^2). Window: samples at '
               f't >= {after:g} s.', header, rows)
    header = ['run', 'scenario', 'law', 'mode', 'effort'] + \
        ['TV u1 thrust', 'TV u2 torque x', 'TV u3 torque y', 'TV u4 torque z']
    rows = []
    for run in runs:
        info = run['info']
        for source, tv in run['metrics']['tv'].items():
            rows.append([run['label'], info['scenario'], info['law'], info['mode'], source] +
                        [tv[key] for key in qm.INPUTS])
    variation = ('Total variation of the control inputs',
                 'TV = sum |u_{k+1} - u_k| of thrust u1 [N] and torques u2-u4 [N m]; "total" '
                 'is nominal + compensation.', header, rows)
    return [indices, variation]

"""The flight report as one self-contained HTML page (``report.html`` beside ``report.md``).

Every figure is a PNG embedded as a data URI and the style sheet is inline, so the page opens
from a disk, a mail or a CI artifact without a network. Besides the markdown report's plots
and tables, each run gets: its 3-D path (and the target's), the camera's view at a few
instants with the tracked corners and the centroid drawn (the tracker's core replayed over
the recorded images with the run's parameters), the errors over time with the scenario's
events marked, the observer's estimates, and the motor commands against their bounds with the
steps where the allocator bounded a wanted command.
"""
import base64
import dataclasses
import html
import math
import os

import numpy as np
import yaml

from qt_bringup.bag_reader import first_detection, horizontal_distance
from qt_bringup.report import _param, format_cell

PAGE_TOPICS = ['/target/odom', '/observer/disturbance', '/observer/rotor_faults',
               '/motors/command', '/supervisor/state']
CAMERA_TOPIC = '/camera/image_raw'
CAMERA_VIEWS = 4          # instants shown of the camera
MOTOR_COLORS = ('tab:blue', 'tab:orange', 'tab:green', 'tab:red')
STYLE = """
body { font-family: sans-serif; max-width: 60em; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.45; }
h1 { border-bottom: 2px solid #444; padding-bottom: .2em; }
h2 { margin-top: 2em; border-bottom: 1px solid #bbb; }
table { border-collapse: collapse; margin: 1em 0; font-size: .85em; }
th, td { border: 1px solid #ccc; padding: .25em .5em; text-align: right; }
th { background: #f0f0f0; }
td.text, th.text { text-align: left; }
.passed { color: #1a7f37; font-weight: bold; }
.failed { color: #cf222e; font-weight: bold; }
figure { margin: 1.5em 0; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: .9em; color: #555; margin-top: .3em; }
.table-wrap { overflow-x: auto; }
"""


def scenario_events(run_dir):
    """([(t [s], label)], [(start, end, label)]): the plant's scheduled events and its gusts
    and blower bursts from the run's parameters (empty if unknown)."""
    def loaded(name):
        try:
            return yaml.safe_load(_param(run_dir, 'plant', name) or '') or []
        except yaml.YAMLError:
            return []
    events = []
    for event in loaded('schedule'):
        if isinstance(event, dict) and 't' in event:
            detail = {'rotor_loss': lambda e: f"M{e.get('rotor')} LoE {e.get('value')}",
                      'push': lambda e: 'push', 'wind': lambda e: 'wind',
                      'mass_change': lambda e: 'payload'}.get(event.get('kind'),
                                                              lambda e: str(e.get('kind')))
            events.append((float(event['t']), detail(event)))
    spans = []
    for wind in loaded('wind'):
        if isinstance(wind, dict) and wind.get('kind') == 'gust':
            start = float(wind.get('start', 0.0))
            spans.append((start, start + float(wind.get('duration', 0.0)), 'gust'))
    return events, spans


def _mark_events(axes, events, spans, label=True):
    for ax in axes:
        for start, end, name in spans:
            ax.axvspan(start, end, color='tab:cyan', alpha=0.12)
        for t, name in events:
            ax.axvline(t, color='0.35', linestyle='--', linewidth=0.8)
    if label:
        top = axes[0]
        for t, name in events:
            top.annotate(name, (t, 1.0), xycoords=('data', 'axes fraction'), rotation=90,
                         fontsize=7, va='top', ha='right', color='0.25')
        for start, end, name in spans:
            top.annotate(name, ((start + end) / 2, 1.0), xycoords=('data', 'axes fraction'),
                         fontsize=7, va='top', ha='center', color='tab:cyan')


def _series(messages, topic, values):
    from qt_bringup.bag_reader import stamps
    found = messages.get(topic) or []
    if not found:
        return None
    return stamps(found), np.array([values(m) for m in found], dtype=float)


def tracker_params(run_dir):
    """The TrackerParams the run's tracker ran with (its preset and tracker.* overrides)."""
    from qt_vision.nodes.tracker import PRESETS
    path = os.path.join(run_dir, 'params', 'tracker.yaml')
    with open(path, encoding='utf-8') as stream:
        values = (yaml.safe_load(stream) or {}).get('tracker', {}).get('ros__parameters', {})
    params = PRESETS[values.get('preset', 'thesis')]
    nested = values.get('tracker') if isinstance(values.get('tracker'), dict) else {}
    overrides = {**nested, **{k.split('.', 1)[1]: v for k, v in values.items()
                              if k.startswith('tracker.')}}
    names = {f.name for f in dataclasses.fields(params)}
    return dataclasses.replace(params, **{k: v for k, v in overrides.items() if k in names})


def camera_views(run_dir, bag_dir, instants):
    """[(t, image, Track)] at the frames nearest ``instants`` [s]: the tracker's core
    replayed over every recorded frame with the run's parameters."""
    from qt_bringup.bag_reader import read_messages, stamps
    from qt_vision.tracker import TargetTracker, decode_image
    if not instants or not os.path.exists(os.path.join(run_dir, 'params', 'tracker.yaml')):
        return []
    images = read_messages(bag_dir, [CAMERA_TOPIC]).get(CAMERA_TOPIC) or []
    if not images:
        return []
    t = stamps(images)
    wanted = sorted({int(np.argmin(np.abs(t - instant))) for instant in instants})
    tracker = TargetTracker(tracker_params(run_dir))
    views = []
    for index, msg in enumerate(images[:wanted[-1] + 1]):
        image = decode_image(msg.encoding, msg.height, msg.width, msg.step, bytes(msg.data))
        track = tracker.update(image, t[index])
        if index in wanted:
            views.append((float(t[index]), image, track))
    return views


def _views_instants(messages, events, duration):
    """Up to CAMERA_VIEWS instants: the acquisition, then half a second after each event, then
    evenly through the rest of the run."""
    from qt_bringup.bag_reader import stamps
    tracks = messages.get('/target/track') or []
    if not tracks:
        return []
    acquired = first_detection(tracks)
    instants = [acquired + 0.5] if acquired is not None else [float(stamps(tracks)[0])]
    instants += [when + 0.5 for when, _ in events if when + 0.5 < duration]
    instants += list(np.linspace(instants[0], duration, CAMERA_VIEWS + 2)[1:-1])
    return sorted(instants[:CAMERA_VIEWS])


def run_figures(run, messages, out_dir, prefix):
    """The page's own figures of one run (PNG paths by name, with their captions)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from qt_bringup.bag_reader import odometry_positions, stamps
    figures = {}

    def finish(fig, name, caption):
        fig.tight_layout()
        path = os.path.join(out_dir, f'{prefix}{name}.png')
        fig.savefig(path, dpi=90)
        plt.close(fig)
        figures[name] = (path, caption)

    tracking = run['tracking']
    events, spans = scenario_events(run['run_dir'])
    target = messages.get('/target/odom') or []
    t_target, p_target = odometry_positions(target) if target else (None, None)

    if tracking is not None:  # the 3-D path
        fig = plt.figure(figsize=(7, 5.5))
        ax = fig.add_subplot(projection='3d')
        p = tracking['position']
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color='tab:blue', label='vehicle')
        ax.scatter(*p[0], color='tab:blue', marker='o', s=20)
        if target:
            ax.plot(p_target[:, 0], p_target[:, 1], p_target[:, 2], color='tab:red',
                    label='target')
            ax.scatter(*p_target[0], color='tab:red', marker='o', s=20)
        for when, name in events:
            i = min(np.searchsorted(tracking['t'], when), len(p) - 1)
            ax.scatter(*p[i], color='k', marker='x', s=30)
            ax.text(*p[i], f' {name}', fontsize=7)
        ax.set_xlabel('x [m]'), ax.set_ylabel('y [m]'), ax.set_zlabel('z [m]')
        span = max(np.ptp(p[:, 0]), np.ptp(p[:, 1]), 0.5)
        middle = (p[:, :2].max(axis=0) + p[:, :2].min(axis=0)) / 2
        ax.set_xlim(middle[0] - span / 2, middle[0] + span / 2)
        ax.set_ylim(middle[1] - span / 2, middle[1] + span / 2)
        ax.set_zlim(0, max(p[:, 2].max() * 1.1, 0.5))
        ax.legend(loc='upper left', fontsize='small')
        finish(fig, 'path', 'The 3-D path of the vehicle (true state) and of the target (its '
                            'recorded odometry); dots: start, crosses: scheduled events.')

    if tracking is not None:  # errors over time with the events
        rows = 2 if target else 1
        fig, axes = plt.subplots(rows, 1, sharex=True, figsize=(8, 2.6 * rows + 0.6),
                                 squeeze=False)
        axes = axes[:, 0]
        t, e = tracking['t'], tracking['error']
        clipped = None
        if target:  # the distance that matters first, when there is a target
            gap = horizontal_distance(t, tracking['position'], target)
            axes[0].plot(t, gap, color='tab:red')
            axes[0].set_ylabel('to the target,\nhorizontal [m]')
            acquired = first_detection(messages.get('/target/track') or [])
            if acquired is not None:
                axes[0].axvline(acquired, color='tab:green', linewidth=1.0)
                axes[0].annotate('acquired', (acquired, 0.5), xycoords=('data', 'axes fraction'),
                                 rotation=90, fontsize=7, va='center', ha='right',
                                 color='tab:green')
                after = gap[t >= acquired]
                top = max(0.3, 1.5 * float(np.percentile(after, 95))) if after.size else None
                if top is not None and top < gap.max():
                    axes[0].set_ylim(0.0, top)
                    clipped = top
        axes[-1].plot(t, np.linalg.norm(e[:, :3], axis=1), color='tab:blue')
        axes[-1].set_ylabel('|position error|\nto the reference [m]')
        for ax in axes:
            ax.grid(True, alpha=0.3)
        axes[-1].set_xlabel('t [s]')
        _mark_events(axes, events, spans)
        finish(fig, 'errors', ('The horizontal distance from the vehicle to the target (green: '
                               'acquisition' + (f'; axis cut at {clipped:.2f} m to show the '
                                                'tracking' if clipped else '') + '), and the '
                               if target else 'The ') + 'position error (state minus the '
               'reference it was given; an MPC reference leads the vehicle by design); dashed '
               'lines: scheduled events, shaded: gusts.')

    disturbance = _series(messages, '/observer/disturbance',
                          lambda m: (m.position_axes.x, m.position_axes.y, m.position_axes.z))
    faults = _series(messages, '/observer/rotor_faults', lambda m: m.loss_of_effectiveness)
    if disturbance is not None or faults is not None:  # the observer's estimates
        fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5.2))
        if disturbance is not None:
            for i, name in enumerate('xyz'):
                axes[0].plot(disturbance[0], disturbance[1][:, i], label=name)
            axes[0].legend(fontsize='small', ncol=3)
        axes[0].set_ylabel('UDE estimate\n[m/s^2]')
        if faults is not None:
            for i in range(4):
                axes[1].plot(faults[0], faults[1][:, i], color=MOTOR_COLORS[i], label=f'M{i + 1}')
            axes[1].legend(fontsize='small', ncol=4)
        axes[1].set_ylabel('estimated LoE [1]')
        axes[1].set_xlabel('t [s]')
        for ax in axes:
            ax.grid(True, alpha=0.3)
        _mark_events(axes, events, spans)
        finish(fig, 'observer', "The observer's estimates: the UDE's lumped disturbance per "
                                'axis and the rotor-fault observer\'s loss of effectiveness '
                                'per rotor.')

    commands = messages.get('/motors/command') or []
    if commands:  # motor commands against their bounds
        t = stamps(commands)
        u = np.array([m.command for m in commands], dtype=float)
        saturated = np.array([m.saturated for m in commands], dtype=bool)
        fig, ax = plt.subplots(figsize=(8, 3.6))
        for i in range(4):
            ax.plot(t, u[:, i], color=MOTOR_COLORS[i], linewidth=0.8, label=f'M{i + 1}')
            ax.scatter(t[saturated[:, i]], u[saturated[:, i], i], color=MOTOR_COLORS[i],
                       marker='|', s=40)
        for bound in (0.0, 1.0):
            ax.axhline(bound, color='k', linewidth=1.0)
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel('motor command [1]'), ax.set_xlabel('t [s]')
        ax.legend(fontsize='small', ncol=4, loc='lower right')
        ax.grid(True, alpha=0.3)
        _mark_events([ax], events, spans)
        mode = run['info'].get('mode')
        finish(fig, 'motors', f'The motor commands (allocator mode {mode}) within their bounds '
                              f'[0, 1]; ticks: the {int(saturated.any(axis=1).sum())} steps '
                              'where a wanted command lay outside them and was bounded.')

    duration = float(tracking['t'][-1]) if tracking is not None else 0.0
    views = camera_views(run['run_dir'], run['bag_dir'],
                         _views_instants(messages, events, duration))
    if views:
        recorded = {round(ti * 1e9): (m.raw_u, m.raw_v) if m.detected else None
                    for ti, m in zip(stamps(messages['/target/track']),
                                     messages['/target/track'])}
        fig, axes = plt.subplots(1, len(views), figsize=(3.8 * len(views), 3.3), squeeze=False)
        for ax, (t, image, track) in zip(axes[0], views):
            ax.imshow(image, cmap='gray', vmin=0, vmax=255)
            if len(track.corners):
                ax.scatter(track.corners[:, 0], track.corners[:, 1], s=9, facecolors='none',
                           edgecolors='lime', linewidths=0.8)
            if all(math.isfinite(v) for v in track.raw_centroid):
                ax.scatter(*track.raw_centroid, marker='+', s=120, color='red', linewidths=1.5)
            if recorded.get(round(t * 1e9)) is not None:
                ax.scatter(*recorded[round(t * 1e9)], marker='x', s=60, color='deepskyblue',
                           linewidths=1.0)
            state = 'detected' if track.detected else track.reason_code.replace('_', ' ')
            ax.set_title(f't = {t:.2f} s: {state}', fontsize=9)
            ax.set_axis_off()
        finish(fig, 'camera', "The downward camera at a few instants (after acquisition and "
                              "after each event): the tracker's kept corners (green) and the "
                              "centroid (4.21) (red +), from its core replayed over the recorded "
                              'frames, and the centroid the run recorded on /target/track '
                              '(blue x; on the red + when the replay agrees).')
    return figures


def _data_uri(path):
    with open(path, 'rb') as stream:
        return 'data:image/png;base64,' + base64.b64encode(stream.read()).decode('ascii')


def _table(header, rows):
    def cell(value, head=False):
        text = html.escape(format_cell(value) if not isinstance(value, str) else value)
        tag = 'th' if head else 'td'
        kind = ' class="text"' if isinstance(value, str) or value is None else ''
        return f'<{tag}{kind}>{text}</{tag}>'
    lines = ['<div class="table-wrap"><table>']
    if header:
        lines.append('<tr>' + ''.join(cell(h, True) for h in header) + '</tr>')
    lines += ['<tr>' + ''.join(cell(v) for v in row) + '</tr>' for row in rows]
    return '\n'.join(lines + ['</table></div>'])


def _figure(path, caption):
    return (f'<figure><img src="{_data_uri(path)}" alt="{html.escape(caption)}">'
            f'<figcaption>{html.escape(caption)}</figcaption></figure>')


def write_page(runs, tables, plots, out_dir):
    """Write ``out_dir/report.html``: per run its summary, criteria and figures
    (``run['figures']``), then ``tables`` [(title, text, header, rows)] and the overlaid
    ``plots`` [(path, caption)]. Returns the path."""
    body = ['<h1>Flight report</h1>']
    for run in runs:
        summary = run.get('summary') or {}
        outcome = summary.get('outcome') or 'unknown'
        css = 'passed' if outcome == 'passed' else 'failed'
        body.append(f"<h2>{html.escape(run['label'])} "
                    f'<span class="{css}">{html.escape(outcome)}</span></h2>')
        if summary.get('description'):
            body.append(f"<p>{html.escape(summary['description'])}</p>")
        facts = [('bag', run['bag_dir']), ('seed', summary.get('seed')),
                 ('simulated time [s]', summary.get('simulated_time')),
                 ('wall time [s]', summary.get('wall_time')),
                 ('law / allocation', f"{run['info'].get('law')} / {run['info'].get('mode')}"),
                 ('observer', run['info'].get('observer')),
                 ('supervisor modes', ', '.join(summary.get('modes_entered') or []) or None)]
        body.append(_table(None, [[k, '' if v is None else str(v)] for k, v in facts]))
        criteria = summary.get('criteria') or []
        if criteria:
            body.append('<h3>Criteria</h3>')
            rows = [[c['name'], 'passed' if c['passed'] else 'FAILED', c['detail']]
                    for c in criteria]
            body.append(_table(['criterion', 'verdict', 'measured'], rows)
                        .replace('<td class="text">passed</td>',
                                 '<td class="text passed">passed</td>')
                        .replace('<td class="text">FAILED</td>',
                                 '<td class="text failed">FAILED</td>'))
        for problem in summary.get('problems') or []:
            body.append(f'<p class="failed">problem: {html.escape(problem)}</p>')
        for name in ('path', 'camera', 'errors', 'observer', 'motors'):
            if name in run['figures']:
                body.append(_figure(*run['figures'][name]))
    for title, text, header, rows in tables:
        body += [f'<h2>{html.escape(title)}</h2>', f'<p>{html.escape(text)}</p>',
                 _table(header, rows)]
    if plots:
        body.append('<h2>' + ('All runs overlaid' if len(runs) > 1 else 'Time plots') + '</h2>')
        body += [_figure(path, caption) for path, caption in plots]
    page = ('<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            '<title>Flight report</title>\n<style>' + STYLE + '</style>\n</head>\n<body>\n'
            + '\n'.join(body) + '\n</body>\n</html>\n')
    path = os.path.join(out_dir, 'report.html')
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write(page)
    return path

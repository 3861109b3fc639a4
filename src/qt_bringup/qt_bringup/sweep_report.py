"""``qt report SWEEP_DIR``: a markdown comparison of a sweep's runs, with a plot per axis.

For every axis with more than one value: a PNG with that axis on x and, on y, the position RMSE
(3-D, from the table's per-axis RMSE) and the outcome (passed, failed, crashed), one line per
combination of the other axes' values; and the first value of the axis, in the spec's order, at
which each such combination no longer passes. Then the results table itself.
"""
import csv
import json
import math
import os

from qt_bringup.report import markdown_table


def is_sweep_dir(path):
    return os.path.isfile(os.path.join(path, 'sweep.json'))


def _number(text):
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def position_rmse(row):
    """3-D position RMSE [m] of a table row, from its x, y, z RMSE (None if missing)."""
    parts = [_number(row.get(f'{axis}_rmse')) for axis in 'xyz']
    return None if None in parts else math.sqrt(sum(p * p for p in parts))


def load(sweep_dir):
    """(spec as sweep.json holds it, table rows keyed by run)."""
    with open(os.path.join(sweep_dir, 'sweep.json'), encoding='utf-8') as stream:
        spec = json.load(stream)
    path = os.path.join(sweep_dir, 'results.csv')
    rows = {}
    if os.path.isfile(path):
        with open(path, encoding='utf-8') as stream:
            rows = {row['run']: row for row in csv.DictReader(stream)}
    return spec, rows


def lines_of(spec, rows, axis):
    """{label of the other axes' values: [(axis value, row or None), ...]} in the spec's order."""
    others = [name for name in spec['axes'] if name != axis and len(spec['axes'][name]) > 1]
    lines = {}
    for run in spec['runs']:
        point = run['point']
        label = ', '.join(f'{name}={point[name]}' for name in others) or 'all runs'
        lines.setdefault(label, []).append((point[axis], rows.get(run['key'])))
    return lines


def first_failing(line):
    """The first axis value whose run did not pass; 'none' if every flown run passed, 'not
    flown' if none was flown."""
    flown = [(value, row) for value, row in line if row is not None]
    for value, row in flown:
        if row['outcome'] != 'passed':
            return value
    return 'none' if flown else 'not flown'


def _plot(spec, rows, axis, path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    values = spec['axes'][axis]
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    position = {json.dumps(v): (v if numeric else i) for i, v in enumerate(values)}
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(8, 6),
                                      gridspec_kw={'height_ratios': [3, 1]})
    for label, line in lines_of(spec, rows, axis).items():
        flown = [(position[json.dumps(v)], row) for v, row in line if row is not None]
        x = [p for p, _ in flown]
        rmse = [position_rmse(row) for _, row in flown]
        drawn = top.plot(x, [math.nan if r is None else r for r in rmse], marker='o',
                         label=label)[0]
        code = [2 if row['crashed'] == 'True' else (0 if row['outcome'] == 'passed' else 1)
                for _, row in flown]
        bottom.plot(x, code, marker='o', linestyle='', color=drawn.get_color())
    top.set_ylabel('position RMSE [m]')
    top.grid(True)
    top.legend(fontsize='small', loc='best')
    top.set_title(f'{spec["name"]}: {axis}')
    bottom.set_yticks([0, 1, 2], ['passed', 'failed', 'crashed'])
    bottom.set_ylim(-0.5, 2.5)
    bottom.grid(True)
    bottom.set_xlabel(axis)
    if not numeric:
        bottom.set_xticks(range(len(values)), [str(v) for v in values])
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_sweep_report(sweep_dir, out_dir):
    """Write ``out_dir``/report.md (and a PNG per axis with several values); its path."""
    spec, rows = load(sweep_dir)
    os.makedirs(out_dir, exist_ok=True)
    flown = [rows[run['key']] for run in spec['runs'] if run['key'] in rows]
    outcomes = {}
    for row in flown:
        outcomes[row['outcome']] = outcomes.get(row['outcome'], 0) + 1
    lines = [f'# Sweep {spec["name"]}', '',
             f'Scenario `{spec["scenario"]}`; {len(flown)} of {len(spec["runs"])} runs flown '
             f'({", ".join(f"{n} {k}" for k, n in sorted(outcomes.items())) or "none"}); '
             f'fixed overrides: {spec["set"] or "none"}; source {spec["source"][:12]}.', '']
    lines += markdown_table(['axis', 'values'], [[f'`{k}`', ', '.join(map(str, v))]
                                         for k, v in spec['axes'].items()])
    for index, axis in enumerate(spec['axes']):
        if len(spec['axes'][axis]) < 2:
            continue
        name = f'axis{index + 1}.png'
        _plot(spec, rows, axis, os.path.join(out_dir, name))
        lines += ['', f'## {axis}', '', f'![{axis}]({name})', '',
                  f'First value of `{axis}` (in the spec\'s order) that does not pass:', '']
        lines += markdown_table(['other axes', f'first failing {axis}'],
                        [[label, first_failing(line)]
                         for label, line in lines_of(spec, rows, axis).items()])
    header = list(spec['axes']) + ['outcome', 'crashed', 'modes', 'position RMSE [m]',
                                   'z IAE', 'RTF', 'error']
    table = []
    for run in spec['runs']:
        row = rows.get(run['key'])
        if row is None:
            table.append([str(run['point'][a]) for a in spec['axes']] + ['not flown'] +
                         [None] * 6)
            continue
        table.append([row[a] for a in spec['axes']] +
                     [row['outcome'], row['crashed'], row['modes_entered'] or None,
                      position_rmse(row), _number(row.get('z_iae')), _number(row.get('rtf')),
                      (row['error'] or '')[:80] or None])
    lines += ['', '## Runs', ''] + markdown_table(header, table)
    path = os.path.join(out_dir, 'report.md')
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines) + '\n')
    return path

"""`qt sweep`: a spec is checked before any run, its grid flown as `qt run`s (each on a ROS domain
of its own), tabled, interrupted cleanly and resumed without flying a finished run again."""
import csv
import glob
import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest
import yaml

from conftest import ROOT
from qt_bringup.scenario import ScenarioError
from qt_bringup.sweep import (Sweep, axis_values, field_steps, source_fingerprint, spec_path,
                              with_field)
from qt_bringup.sweep_report import first_failing, lines_of, position_rmse

SAMPLED = 8  # runs of the library sweep flown
QUICK = {'scenario': 'hover', 'axes': {'duration': [1.0], 'seed': [1, 2],
                                       'allocator.mode': ['clip', 'wrench_qp']}}


def spec_file(tmp_path, spec, name='spec'):
    path = tmp_path / f'{name}.yaml'
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return str(path)


def sweep_command(spec, out, *extra):
    return [sys.executable, '-m', 'qt_bringup.cli', 'sweep', spec, '--out', str(out), *extra]


# ---------------------------------------------------------------------------- the spec
def test_axis_values_are_lists_or_integer_ranges():
    assert axis_values('seed', 'range(1, 4)') == [1, 2, 3]
    assert axis_values('seed', 'range(0, 10, 5)') == [0, 5]
    assert axis_values('allocator.mode', ['clip']) == ['clip']
    for bad, words in (([], 'empty'), ('range(1)', 'neither a list'), (3, 'expected a list'),
                       ('range(1, 3, 0)', 'step 0')):
        with pytest.raises(ScenarioError, match=words):
            axis_values('seed', bad)


def test_field_paths_name_fields_and_list_items():
    assert field_steps('events[0].value') == ['events', 0, 'value']
    assert field_steps('initial_state.yaw') == ['initial_state', 'yaw']
    for bad, words in (('event[0].value', 'unknown scenario field'), ('[0]', 'not a field path'),
                       ('events[x]', 'not a field path'), ('events..value', 'not a field path')):
        with pytest.raises(ScenarioError, match=words):
            field_steps(bad)
    data = {'events': [{'t': 1.0, 'value': 0.2}], 'seed': 1}
    changed = with_field(data, 'events[0].value', 0.6)
    assert changed['events'][0]['value'] == 0.6 and data['events'][0]['value'] == 0.2
    with pytest.raises(ScenarioError, match='index 1 is past the end'):
        with_field(data, 'events[1]', {})
    with pytest.raises(ScenarioError, match='has no wind'):
        with_field(data, 'wind[0].speed', 3.0)
    with pytest.raises(ScenarioError, match="has no 'valeu' there"):  # a typo flies nothing
        with_field(data, 'events[0].valeu', 0.6)
    assert with_field(data, 'duration', 3.0)['duration'] == 3.0  # a top-level field may be new


def test_the_grid_is_every_combination_in_order_or_a_seeded_sample(tmp_path):
    sweep = Sweep(spec_file(tmp_path, QUICK), ROOT)
    points = [run['point'] for run in sweep.runs]
    assert points == [{'duration': 1.0, 'seed': s, 'allocator.mode': m}
                      for s in (1, 2) for m in ('clip', 'wrench_qp')]
    assert sweep.runs[0]['set'] == ['allocator.mode=clip']
    assert sweep.runs[0]['scenario']['duration'] == 1.0 and sweep.runs[3]['scenario']['seed'] == 2
    assert len({run['key'] for run in sweep.runs}) == 4
    assert [r['key'] for r in Sweep(spec_file(tmp_path, QUICK), ROOT).runs] == \
        [r['key'] for r in sweep.runs]  # the same spec and code: the same runs (resume)
    sampled = dict(QUICK, sample={'count': 2, 'seed': 3})
    first, again = (Sweep(spec_file(tmp_path, sampled), ROOT).runs for _ in range(2))
    assert len(first) == 2 and [r['key'] for r in first] == [r['key'] for r in again]
    assert {r['key'] for r in first} <= {r['key'] for r in sweep.runs}
    with pytest.raises(ScenarioError, match='exceeds the grid'):
        Sweep(spec_file(tmp_path, dict(QUICK, sample={'count': 5})), ROOT)
    with pytest.raises(ScenarioError, match='are the same run'):
        Sweep(spec_file(tmp_path, dict(QUICK, axes={'seed': [1, 1]})), ROOT)
    with pytest.raises(ScenarioError, match=r"unknown fields \['axez'\]"):
        Sweep(spec_file(tmp_path, {'scenario': 'hover', 'axez': {}}), ROOT)


def test_set_fixes_fields_and_parameters_of_every_run(tmp_path):
    """`set:` gives every run a scenario field (here the criteria) or a parameter; a field the
    scenario lacks is refused naming set:."""
    spec = dict(QUICK, set={'success': {'no_crash': True}, 'controller.law': 'hyperbolic'})
    sweep = Sweep(spec_file(tmp_path, spec), ROOT)
    assert all(run['scenario']['success'] == {'no_crash': True} for run in sweep.runs)
    assert sweep.runs[0]['set'] == ['allocator.mode=clip', 'controller.law=hyperbolic']
    for bad, words in (({'succes': {}}, "set: succes: unknown scenario field 'succes'"),
                       ({'events[0].value': 0.2}, 'set: events[0].value: the scenario has no')):
        with pytest.raises(ScenarioError, match=re.escape(words)):
            Sweep(spec_file(tmp_path, dict(QUICK, set=bad)), ROOT)


def test_the_source_fingerprint_follows_every_file_but_caches(tmp_path):
    (tmp_path / 'src' / '__pycache__').mkdir(parents=True)
    (tmp_path / 'src' / 'a.py').write_text('x = 1\n')
    first = source_fingerprint(str(tmp_path))
    (tmp_path / 'src' / '__pycache__' / 'a.cpython-311.pyc').write_bytes(b'cache')
    assert source_fingerprint(str(tmp_path)) == first
    (tmp_path / 'src' / 'a.py').write_text('x = 2\n')
    second = source_fingerprint(str(tmp_path))
    (tmp_path / 'src' / 'b.yaml').write_text('')
    assert len({first, second, source_fingerprint(str(tmp_path))}) == 3


def test_the_report_finds_the_first_failing_value_per_line():
    """Along an axis, each combination of the other axes is a line; its first failing value is
    the first in the spec's order whose run did not pass."""
    spec = {'axes': {'loe': [0.2, 0.4, 0.6], 'mode': ['clip', 'thesis_qp']},
            'runs': [{'key': f'{loe}-{mode}', 'point': {'loe': loe, 'mode': mode}}
                     for loe in (0.2, 0.4, 0.6) for mode in ('clip', 'thesis_qp')]}
    outcome = {'0.2-clip': 'passed', '0.4-clip': 'failed', '0.6-clip': 'failed',
               '0.2-thesis_qp': 'passed', '0.4-thesis_qp': 'passed', '0.6-thesis_qp': 'failed'}
    rows = {key: {'outcome': value, 'x_rmse': '0.3', 'y_rmse': '0.4', 'z_rmse': '0'}
            for key, value in outcome.items()}
    lines = lines_of(spec, rows, 'loe')
    assert list(lines) == ['mode=clip', 'mode=thesis_qp']
    assert [first_failing(line) for line in lines.values()] == [0.4, 0.6]
    assert [first_failing(line) for line in lines_of(spec, rows, 'mode').values()] == \
        ['none', 'clip', 'clip']
    del rows['0.4-thesis_qp'], rows['0.6-thesis_qp']
    assert first_failing(lines_of(spec, rows, 'loe')['mode=thesis_qp']) == 'none'
    assert first_failing([(0.2, None)]) == 'not flown'
    assert position_rmse(rows['0.2-clip']) == pytest.approx(0.5)
    assert position_rmse({'x_rmse': '', 'y_rmse': '0', 'z_rmse': '0'}) is None


@pytest.mark.parametrize('axes, words', [
    ({'events[0].value': [0.2, 1.4]}, 'axes: events[0].value = 1.4: plant: '),
    ({'allocator.moed': ['clip']}, "axes: allocator.moed = 'clip': allocator: unknown parameter"),
])
def test_a_value_the_scenario_or_a_node_refuses_stops_the_sweep_before_any_run(tmp_path, axes,
                                                                                  words):
    """Given an axis value the plant or a node refuses, `qt sweep` exits 2 with one line naming
    the axis and the value, and writes nothing."""
    spec = spec_file(tmp_path, {'scenario': 'ch5_loe40_hover', 'axes': axes})
    result = subprocess.run(sweep_command(spec, tmp_path / 'out'), cwd=ROOT, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'qt sweep: {words}'), result.stderr
    assert not (tmp_path / 'out').exists()


# ---------------------------------------------------------------------------- flown
def dask_cluster(directory):
    """A Dask scheduler and two single-thread workers over TCP on localhost, each started with
    Dask's own command (`qt dask`); (processes, scheduler address)."""
    address_file = directory / 'scheduler.json'
    command = [sys.executable, '-m', 'qt_bringup.cli', 'dask']
    processes = [subprocess.Popen(command + ['scheduler', '--host', '127.0.0.1', '--port', '0',
                                             '--no-dashboard', '--scheduler-file',
                                             str(address_file)], cwd=ROOT,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    processes += [subprocess.Popen(command + ['worker', '--scheduler-file', str(address_file),
                                              '--nthreads', '1', '--name', f'w{n}',
                                              '--no-dashboard'], cwd=ROOT,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                   for n in (1, 2)]
    deadline = time.monotonic() + 60
    while not address_file.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    return processes, json.loads(address_file.read_text())['address']


def failed_status(table):
    """The exit status of a sweep whose table is ``table``: 1 if a run did not pass."""
    return int(any(row['outcome'] != 'passed' for row in table))


def library_sample(directory):
    """The library sweep loe_allocator (LoE x allocation mode x observer), 8 of its 54 runs
    (a seeded sample), each flying 1 s, its indices from 0.5 s."""
    with open(spec_path('loe_allocator'), encoding='utf-8') as stream:
        spec = yaml.safe_load(stream)
    spec['axes']['duration'] = [1.0]
    spec['sample'] = {'count': SAMPLED, 'seed': 1}
    spec['metrics_after'] = 0.5
    return spec


@pytest.fixture(scope='module')
def flown(tmp_path_factory):
    """An 8-run library sweep flown locally one at a time, interrupted (SIGINT, as Ctrl-C) once
    its first run is done; resumed on a Dask cluster of two workers; started a third time; and
    its second run flown alone by the local engine elsewhere. The first start inherits SIGINT
    ignored, as a background job of a script does (`cmd &`): qt takes it all the same."""
    directory = tmp_path_factory.mktemp('sweep')
    sample = library_sample(directory)
    spec = spec_file(directory, sample, 'loe_sample')
    out = directory / 'out'
    first = subprocess.Popen(sweep_command(spec, out, '--workers', '1'), cwd=ROOT,
                             stderr=subprocess.PIPE, text=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    cluster, address = dask_cluster(directory)
    try:
        deadline = time.monotonic() + 300
        while not glob.glob(str(out / 'runs' / '*' / 'row.json')) and \
                time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(2.0)  # the second run is in flight
        first.send_signal(signal.SIGINT)
        interrupted = (first.wait(timeout=120), first.stderr.read(), os.listdir(out / 'runs'))
        resumed = subprocess.run(sweep_command(spec, out, '--engine', 'dask', '--scheduler',
                                               address), cwd=ROOT, capture_output=True,
                                 text=True, timeout=900)
    finally:
        for process in cluster:
            process.terminate()
        for process in cluster:
            process.wait(timeout=60)
    with open(out / 'results.csv', encoding='utf-8') as stream:
        table = list(csv.DictReader(stream))
    again = subprocess.run(sweep_command(spec, out), cwd=ROOT, capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == failed_status(table), again.stderr
    with open(out / 'results.csv', encoding='utf-8') as stream:
        table_again = list(csv.DictReader(stream))
    second = Sweep(spec, ROOT).runs[1]['point']
    alone = spec_file(directory, dict(sample, sample=None, axes={
        axis: [value] for axis, value in second.items()}), 'alone')
    result = subprocess.run(sweep_command(alone, directory / 'alone'), cwd=ROOT,
                            capture_output=True, text=True, timeout=300)
    with open(directory / 'alone' / 'results.csv', encoding='utf-8') as stream:
        local = list(csv.DictReader(stream))
    assert result.returncode == failed_status(local), result.stderr
    return {'out': out, 'interrupted': interrupted, 'resumed': resumed, 'table': table,
            'again': again, 'table_again': table_again, 'spec': spec, 'local': local}


def test_an_interrupted_sweep_keeps_its_finished_runs_only(flown):
    status, stderr, runs = flown['interrupted']
    assert status == 130, stderr
    assert 'interrupted' in stderr and f'[1/{SAMPLED}]' in stderr, stderr
    assert f'[2/{SAMPLED}]' not in stderr, stderr
    assert len(runs) == 1  # the run in flight was stopped and its directory removed
    assert os.path.isfile(flown['out'] / 'runs' / runs[0] / 'row.json')


def test_a_resumed_sweep_flies_only_what_is_missing_here_on_a_dask_cluster(flown):
    """The resumed sweep flies the eleven missing runs on the cluster (each row names its Dask
    worker); a third start flies nothing and leaves the table as it was."""
    resumed, again, table = flown['resumed'], flown['again'], flown['table']
    assert resumed.returncode == failed_status(table), resumed.stderr
    assert (f'{SAMPLED} runs, 1 already flown, {SAMPLED - 1} to fly, on the Dask cluster'
            in resumed.stderr), resumed.stderr
    assert len(table) == SAMPLED and table[0]['worker'].startswith('worker')
    assert all(row['worker'].split('/')[0] in ('dask worker w1', 'dask worker w2')
               for row in table[1:]), [row['worker'] for row in table]
    assert {row['worker'].split('/')[0] for row in table[1:]} == \
        {'dask worker w1', 'dask worker w2'}  # both workers flew
    assert f'{SAMPLED} runs, {SAMPLED} already flown, 0 to fly' in again.stderr, again.stderr
    assert flown['table_again'] == table


def test_a_run_flown_by_the_cluster_equals_the_same_run_flown_locally(flown):
    """The cluster's row of the second run and the local engine's row of the same run (the
    same key) agree in everything but where and how fast it flew."""
    cluster = flown['table'][1]
    (local,) = flown['local']
    assert local['run'] == cluster['run']
    where = {'worker', 'host', 'wall_time', 'flight_wall_time', 'rtf', 'run_wall_time'}
    assert {k: v for k, v in local.items() if k not in where} == \
        {k: v for k, v in cluster.items() if k not in where}
    assert local['worker'].startswith('worker') and cluster['worker'].startswith('dask')


def test_the_table_has_a_row_per_run_with_what_its_run_recorded(flown):
    """Each row: the axes' values in grid order, the outcome and criteria of the run's own
    summary.json, the indices, wall time, RTF, host and worker."""
    table, sweep = flown['table'], Sweep(flown['spec'], ROOT)
    assert [[row[axis] for axis in sweep.axes] for row in table] == \
        [[str(run['point'][axis]) for axis in sweep.axes] for run in sweep.runs]
    assert len({row['allocator.mode'] for row in table}) > 1
    for row, run in zip(table, sweep.runs):
        assert row['run'] == run['key']
        directory = flown['out'] / 'runs' / run['key'] / 'run'
        summary = json.loads((directory / 'summary.json').read_text())
        assert summary['seed'] == 1 and summary['duration'] == 1.0
        assert row['outcome'] == summary['outcome'] and row['crashed'] == 'False'
        assert float(row['rtf']) == round(summary['simulated_time'] /
                                          summary['flight_wall_time'], 3)
        for criterion in summary['criteria']:
            assert row[f'criterion:{criterion["name"]}'] == str(criterion['passed'])
        for node, name, axis in (('allocator', 'mode', 'allocator.mode'),
                                 ('observer', 'enabled', 'observer.enabled')):
            params = yaml.safe_load((directory / 'params' / f'{node}.yaml').read_text())
            assert str(params[node]['ros__parameters'][name]) == row[axis]
        flown_scenario = yaml.safe_load((directory.parent / f'{sweep.scenario_name}.yaml')
                                        .read_text())
        assert flown_scenario['events'][0]['value'] == float(row['events[0].value'])
        for column in ('z_iae', 'z_ise', 'z_itae', 'z_itse', 'z_rmse', 'tv_thrust', 'rtf',
                       'wall_time', 'flight_wall_time', 'run_wall_time'):
            assert float(row[column]) > 0, (column, row)
        assert row['host'] and row['worker'].startswith(('worker', 'dask worker'))


def test_the_sweep_report_compares_the_runs_along_each_axis(flown):
    """`qt report SWEEP_DIR` writes report.md with the axes, a plot and the first failing value
    for each axis with several values (not the duration), and a row per run."""
    out = flown['out'] / 'report'
    result = subprocess.run([sys.executable, '-m', 'qt_bringup.cli', 'report',
                             str(flown['out']), '--out', str(out)], cwd=ROOT,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    text = (out / 'report.md').read_text()
    failed = sum(row['outcome'] == 'failed' for row in flown['table'])
    assert f'{SAMPLED} of {SAMPLED} runs flown ({failed} failed)' in text, text
    assert '## allocator.mode' in text and '## duration' not in text
    assert (out / 'axis2.png').stat().st_size > 10000
    mode_section = text.split('## allocator.mode')[1].split('\n## ')[0]
    assert '| events[0].value=' in mode_section and 'observer.enabled=' in mode_section
    runs = text.split('## Runs')[1].strip().splitlines()[2:]
    assert [line.split(' | ')[1] for line in runs] == \
        [row['allocator.mode'] for row in flown['table']]

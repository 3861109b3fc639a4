"""Sweeps: one scenario flown over a grid (or a seeded sample of it) of field and parameter values.

A sweep spec is a YAML mapping (docs/SWEEPS.md; the library is ``share/qt_bringup/sweeps``)::

    scenario: ch5_loe40_hover          # a library name or a path
    axes:                              # every combination is a run
      events[0].value: [0.2, 0.4, 0.6] # a scenario field: name, .name and [index] steps
      allocator.mode: [clip, thesis_qp]   # NODE.PARAM: a --set override
      seed: range(1, 4)                # a list, or range(start, stop[, step]) of integers
    set: {observer.enabled: true}      # fixed values of fields or parameters (optional)
    sample: {count: 4, seed: 1}        # a seeded random sample of the grid (optional)
    workers: 2                         # runs at once (optional; --workers wins)
    metrics_after: 4.5                 # [s] the indices count from here (optional, 0)

Every run is a ``qt run`` of its own (its own process group and ROS domain) writing its usual
run directory under ``<sweep dir>/runs/<key>/run``. The key hashes the run's scenario, its
overrides and the source tree (``src/``), so a sweep started again skips every run already
flown by the same code and redoes the rest. ``results.csv`` (and ``results.parquet`` when
pyarrow is installed) has a row per run of the grid that has flown: its axis values, outcome,
criteria, indices, crash, modes, wall time, real-time factor, host and worker process; a run
that fails or dies is a row with its error. Ctrl-C stops the sweep: runs in flight are
interrupted (and flown again next time), finished ones are kept.

Engines: a local pool (:class:`LocalPool`, ``workers`` at a time), or the workers of a Dask
distributed cluster (``scheduler``): each flies its run with its own project in a temporary
directory and returns the directory as a .tar.gz (:func:`fly_on_worker`).
"""
import csv
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
import copy
import hashlib
import io
import itertools
import json
import math
import os
import random
import re
import shutil
import signal
import socket
import subprocess
import sys
import tarfile
import tempfile
import threading
import time

import yaml
from ament_index_python.packages import get_package_share_directory

from qt_bringup.scenario import FIELDS, NODES, ScenarioError, load_scenario, scenario_path

SPEC_FIELDS = {'scenario', 'axes', 'set', 'sample', 'workers', 'metrics_after'}
INDICES = ('iae', 'ise', 'itae', 'itse', 'rmse')
AXES = ('x', 'y', 'z', 'yaw')
INPUTS = ('thrust', 'torque_x', 'torque_y', 'torque_z')
INTERRUPTED = 130  # the exit status of an interrupted sweep (and of an interrupted qt run)
_RANGE = re.compile(r'^range\(\s*(-?\d+)\s*,\s*(-?\d+)\s*(?:,\s*(-?\d+)\s*)?\)$')
_STEP = re.compile(r'\.?([A-Za-z_][A-Za-z_0-9]*)|\[(\d+)\]')


def library_dir():
    return os.path.join(get_package_share_directory('qt_bringup'), 'sweeps')


def spec_path(name_or_path):
    """The file of a sweep spec: a path, or a name in the library."""
    if os.path.isfile(name_or_path):
        return name_or_path
    path = os.path.join(library_dir(), f'{name_or_path}.yaml')
    if os.path.isfile(path):
        return path
    names = sorted(f[:-5] for f in os.listdir(library_dir()) if f.endswith('.yaml'))
    raise ScenarioError(f'no sweep {name_or_path!r}: not a file, and not in the library '
                        f'({", ".join(names)})')


def axis_values(key, values):
    """The list of values of axis ``key`` (a list, or 'range(a, b[, step])')."""
    if isinstance(values, str):
        match = _RANGE.match(values.strip())
        if not match:
            raise ScenarioError(f'axes: {key}: {values!r} is neither a list nor '
                                f'range(start, stop[, step])')
        start, stop, step = (int(v) if v is not None else None for v in match.groups())
        if step == 0:
            raise ScenarioError(f'axes: {key}: range step 0')
        values = list(range(start, stop, step or 1))
    if not isinstance(values, list):
        raise ScenarioError(f'axes: {key}: expected a list of values or range(...), '
                            f'got {values!r}')
    if not values:
        raise ScenarioError(f'axes: {key}: empty, give at least one value')
    return values


def field_steps(key, where='axes'):
    """['events', 0, 'value'] for 'events[0].value'; ScenarioError (naming the spec field
    ``where``) for anything else."""
    steps, position = [], 0
    for match in _STEP.finditer(key):
        if match.start() != position or (position == 0 and match.group(0).startswith('.')):
            break
        steps.append(match.group(1) if match.group(1) is not None else int(match.group(2)))
        position = match.end()
    if position != len(key) or not steps or not isinstance(steps[0], str):
        raise ScenarioError(f'{where}: {key!r} is not a field path (name, .name and [index] '
                            f'steps, e.g. events[0].value) nor NODE.PARAM')
    if steps[0] not in FIELDS:
        raise ScenarioError(f'{where}: {key}: unknown scenario field {steps[0]!r}; fields: '
                            f'{", ".join(sorted(FIELDS))}; NODE.PARAM for a node of '
                            f'{", ".join(sorted(NODES))}')
    return steps


def is_parameter(key):
    """True for NODE.PARAM keys (a --set override), False for scenario fields."""
    node, dot, param = key.partition('.')
    return bool(dot) and node in NODES and bool(param) and '.' not in param


def with_field(data, key, value, where='axes'):
    """A copy of the raw scenario ``data`` with field ``key`` set to ``value`` (errors name the
    spec field ``where``)."""
    data = copy.deepcopy(data)
    steps = field_steps(key, where)
    target = data
    for depth, step in enumerate(steps[:-1]):
        try:
            target = target[step]
        except (KeyError, IndexError, TypeError):
            path = ''.join(f'[{s}]' if isinstance(s, int) else f'.{s}'
                           for s in steps[:depth + 1]).lstrip('.')
            raise ScenarioError(f'{where}: {key}: the scenario has no {path}') from None
    last = steps[-1]
    if isinstance(last, int):
        if not isinstance(target, list) or last >= len(target):
            raise ScenarioError(f'{where}: {key}: index {last} is past the end of the list')
    elif not isinstance(target, dict):
        raise ScenarioError(f'{where}: {key}: {key.rsplit(".", 1)[0]} is not a mapping')
    elif len(steps) > 1 and steps[0] != 'nodes' and last not in target:
        # a typo here would fly identical runs; under nodes.<node> the node refuses unknown names
        raise ScenarioError(f'{where}: {key}: the scenario has no {last!r} there (it has '
                            f'{", ".join(map(str, target)) or "nothing"})')
    target[last] = value
    return data


def source_fingerprint(root):
    """A hash of every file under ``root``/src: results of other code are flown again."""
    digest = hashlib.sha256()
    src = os.path.join(root, 'src')
    for directory, subdirs, files in os.walk(src):
        subdirs[:] = sorted(d for d in subdirs if d != '__pycache__')
        for name in sorted(files):
            if name.endswith('.pyc'):
                continue
            path = os.path.join(directory, name)
            digest.update(os.path.relpath(path, src).encode())
            with open(path, 'rb') as stream:
                digest.update(hashlib.sha256(stream.read()).digest())
    return digest.hexdigest()


class Sweep:
    """A checked sweep spec and its runs (``runs``: one dict per grid point, in grid order)."""

    def __init__(self, name_or_path, root):
        path = spec_path(name_or_path)
        self.name = os.path.splitext(os.path.basename(path))[0]
        try:
            with open(path, encoding='utf-8') as stream:
                spec = yaml.safe_load(stream)
        except yaml.YAMLError as error:
            raise ScenarioError(f'{path}: not valid YAML: {error}') from None
        if not isinstance(spec, dict):
            raise ScenarioError(f'{path}: a sweep spec is a mapping of fields')
        unknown = set(spec) - SPEC_FIELDS
        if unknown:
            raise ScenarioError(f'{path}: unknown fields {sorted(unknown)}; known: '
                                f'{sorted(SPEC_FIELDS)}')
        if 'scenario' not in spec or 'axes' not in spec:
            raise ScenarioError(f'{path}: needs scenario: and axes:')
        self.scenario_file = scenario_path(str(spec['scenario']))
        self.scenario_name = os.path.splitext(os.path.basename(self.scenario_file))[0]
        load_scenario(self.scenario_file)  # the base itself must be a valid scenario
        with open(self.scenario_file, encoding='utf-8') as stream:
            self.base = yaml.safe_load(stream)
        axes = spec['axes']
        if not isinstance(axes, dict) or not axes:
            raise ScenarioError(f'{path}: axes: a mapping of at least one axis to its values')
        self.axes = {str(key): axis_values(str(key), values) for key, values in axes.items()}
        fixed = spec.get('set') or {}
        if not isinstance(fixed, dict):
            raise ScenarioError(f'{path}: set: a mapping of a field path or NODE.PARAM to a '
                                f'value (nodes: {", ".join(sorted(NODES))})')
        self.fixed = {str(k): v for k, v in fixed.items()}
        for key, value in self.fixed.items():  # a bad field path is refused here, once
            if not is_parameter(key):
                self.base = with_field(self.base, key, value, 'set')
        self.workers = self._positive_int(spec, 'workers', os.cpu_count() or 1, path)
        after = spec.get('metrics_after', 0.0)
        if not (isinstance(after, (int, float)) and not isinstance(after, bool)
                and math.isfinite(after) and after >= 0):
            raise ScenarioError(f'{path}: metrics_after: a time >= 0 [s], got {after!r}')
        self.metrics_after = float(after)
        grid = [dict(zip(self.axes, values))
                for values in itertools.product(*self.axes.values())]
        sample = spec.get('sample')
        if sample is not None:
            if not isinstance(sample, dict) or set(sample) - {'count', 'seed'}:
                raise ScenarioError(f'{path}: sample: {{count: N, seed: S}}')
            count = self._positive_int(sample, 'count', None, path)
            if count > len(grid):
                raise ScenarioError(f'{path}: sample: count {count} exceeds the grid\'s '
                                    f'{len(grid)} runs')
            chosen = random.Random(sample.get('seed', 0)).sample(range(len(grid)), count)
            grid = [grid[i] for i in sorted(chosen)]
        self.fingerprint = source_fingerprint(root)
        self.runs = [self._run(point) for point in grid]
        seen = {}
        for run in self.runs:
            if run['key'] in seen:
                raise ScenarioError(f'{path}: axes: {seen[run["key"]]} and {run["point"]} are '
                                    f'the same run (repeated axis values?)')
            seen[run['key']] = run['point']

    @staticmethod
    def _positive_int(spec, key, default, path):
        value = spec.get(key, default)
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise ScenarioError(f'{path}: {key}: an integer >= 1, got {value!r}')
        return value

    def _run(self, point):
        data = self.base  # with the fixed fields
        overrides = {k: v for k, v in self.fixed.items() if is_parameter(k)}
        for key, value in point.items():
            if is_parameter(key):
                overrides[key] = value
            else:
                data = with_field(data, key, value)
        sets = [f'{key}={yaml.safe_dump(value, default_flow_style=True).strip()}'
                .replace('\n...', '') for key, value in sorted(overrides.items())]
        key = hashlib.sha256(json.dumps(
            {'scenario': data, 'set': sets, 'source': self.fingerprint,
             'metrics_after': self.metrics_after},
            sort_keys=True, default=str).encode()).hexdigest()[:16]
        return {'point': point, 'scenario': data, 'set': sets, 'key': key}

    def check(self):
        """Refuse, before any run, every axis value the scenario or a node refuses: each value
        is checked in a run with only that axis changed (every combination's fields load)."""
        from qt_bringup.bringup import parse_overrides
        from qt_bringup.run_parameters import check_parameters, run_parameters
        first = {key: values[0] for key, values in self.axes.items()}
        probes = {}
        for key, values in self.axes.items():
            for value in values:
                probe = self._run(dict(first, **{key: value}))
                probes.setdefault(json.dumps([probe['scenario'], probe['set']], sort_keys=True,
                                             default=str), (key, value, probe))
        with tempfile.TemporaryDirectory(prefix='qt-sweep-') as directory:
            for run in self.runs:
                self._load(run, directory, None)
            for key, value, probe in probes.values():
                scenario = self._load(probe, directory, (key, value))
                try:
                    check_parameters(run_parameters(scenario, parse_overrides(probe['set'])))
                except (ScenarioError, ValueError) as error:
                    raise ScenarioError(f'axes: {key} = {value!r}: {error}') from None

    def _load(self, run, directory, axis):
        path = write_scenario(run, self.scenario_name, directory)
        try:
            return load_scenario(path)
        except ScenarioError as error:
            where = f'{axis[0]} = {axis[1]!r}' if axis else \
                ', '.join(f'{k} = {v!r}' for k, v in run['point'].items())
            message = str(error).replace(f'{path}: ', '')
            raise ScenarioError(f'axes: {where}: {message}') from None


def result_row(run, summary, error, returncode, worker, metrics):
    """The results-table row of one flown run (``summary`` None: it wrote none)."""
    row = {'run': run['key']}
    row.update({key: json.dumps(value) if isinstance(value, (list, dict)) else value
                for key, value in run['point'].items()})
    row['outcome'] = summary['outcome'] if summary else 'error'
    summary, metrics = summary or {}, metrics or {}
    row['error'] = '; '.join(list(summary.get('problems', [])) + ([error] if error else []))[:2000]
    row['exit_status'] = returncode
    row['crashed'] = summary.get('crashed')
    row['modes_entered'] = ' '.join(summary.get('modes_entered', []))
    for criterion in summary.get('criteria', []):
        row[f'criterion:{criterion["name"]}'] = criterion['passed']
    for axis in AXES:
        values = metrics.get('axes', {}).get(axis, {})
        for index in INDICES:
            row[f'{axis}_{index}'] = values.get(index)
    tv = metrics.get('tv', {})
    tv = tv.get('total') or tv.get('nominal') or {}
    for name in INPUTS:
        row[f'tv_{name}'] = tv.get(name)
    flight, simulated = summary.get('flight_wall_time'), summary.get('simulated_time')
    row['wall_time'], row['flight_wall_time'] = summary.get('wall_time'), flight
    row['rtf'] = round(simulated / flight, 3) if flight and simulated else None
    row['host'] = socket.gethostname()
    row['worker'] = worker
    return row


class LocalPool:
    """Starts ``qt run`` processes and interrupts them on request (the executor that calls
    :meth:`fly` bounds how many run at once)."""

    def __init__(self):
        self.live = set()
        self.lock = threading.Lock()
        self.stopping = threading.Event()

    def fly(self, command, log_path, cwd, env):
        """Run ``command`` in a process group of its own; (exit status, worker name, stopped):
        status None when the pool was stopping before it started."""
        with open(log_path, 'w', encoding='utf-8') as log:
            with self.lock:  # not started after interrupt() sent its signals
                if self.stopping.is_set():
                    return None, None, True
                process = subprocess.Popen(command, cwd=cwd, env=env, stdout=log,
                                           stderr=subprocess.STDOUT, start_new_session=True)
                self.live.add(process)
            try:
                status = process.wait()
            finally:
                with self.lock:
                    self.live.discard(process)
        return status, f'{threading.current_thread().name}/pid {process.pid}', \
            self.stopping.is_set()

    def interrupt(self):
        """Stop starting runs; SIGINT to those in flight (they stop their nodes cleanly)."""
        with self.lock:
            self.stopping.set()
            for process in self.live:
                try:
                    os.killpg(process.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass


def write_scenario(run, scenario_name, directory):
    """The run's scenario file in ``directory``, named after the base scenario; its path."""
    path = os.path.join(directory, f'{scenario_name}.yaml')
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump(run['scenario'], stream)
    return path


def _write_json(path, data):
    with open(path + '.tmp', 'w', encoding='utf-8') as stream:
        json.dump(data, stream)
    os.replace(path + '.tmp', path)


def fly_run(run, scenario_name, metrics_after, directory, root, launch):
    """Fly ``run`` into ``directory`` (emptied first): the run's scenario file, qt-run.log, the
    run directory run/ and, when the run wrote a summary, row.json (a run without one, e.g. its
    graph did not come up, is flown again by the next start). ``launch(command, log_path,
    cwd, env)`` starts and waits for the ``qt run`` process: (exit status, worker name,
    stopped: the sweep was interrupted meanwhile). Returns the row, or None for a run the
    interruption stopped (its directory removed; a run that died otherwise is an error row)."""
    from qt_bringup.metrics import run_metrics
    shutil.rmtree(directory, ignore_errors=True)   # an interrupted earlier try
    os.makedirs(directory)
    command = [sys.executable, '-m', 'qt_bringup.cli', 'run',
               write_scenario(run, scenario_name, directory),
               '--out', os.path.join(directory, 'run')]
    for item in run['set']:
        command += ['--set', item]
    env = dict(os.environ)
    env.pop('ROS_DOMAIN_ID', None)  # each run claims a domain of its own: one shared cross-talks
    started = time.monotonic()
    status, worker, stopped = launch(command, os.path.join(directory, 'qt-run.log'), root, env)
    wall = round(time.monotonic() - started, 1)
    if status is None or stopped:  # however it ended, the interruption ended it: fly it again
        shutil.rmtree(directory, ignore_errors=True)
        return None
    summary = metrics = error = None
    try:
        with open(os.path.join(directory, 'run', 'summary.json'), encoding='utf-8') as stream:
            summary = json.load(stream)
        metrics = run_metrics(os.path.join(directory, 'run', 'bag'), metrics_after)
    except Exception as failure:  # noqa: BLE001 - no summary, an unreadable bag: the row says
        with open(os.path.join(directory, 'qt-run.log'), encoding='utf-8',
                  errors='replace') as stream:
            tail = stream.read()[-600:].strip()
        error = f'{type(failure).__name__}: {failure}; qt run said: {tail}'
    row = result_row(run, summary, error, status, worker, metrics)
    row['run_wall_time'] = wall
    if summary is not None:
        _write_json(os.path.join(directory, 'row.json'), row)
    return row


def fly_on_worker(run, scenario_name, metrics_after, fingerprint):
    """A Dask task: fly ``run`` on this worker (its project: QT_ROOT, else the working
    directory) in a temporary directory; (row, the run's directory as .tar.gz bytes). A worker
    whose source tree is not the sweep's (``fingerprint``) flies nothing: an error row."""
    from distributed import get_worker
    root = os.environ.get('QT_ROOT') or os.getcwd()
    name = f'dask worker {get_worker().name}'
    if source_fingerprint(root) != fingerprint:
        return _failed_row(run, f'{name} at {socket.gethostname()}:{root} runs other code '
                                f'than the sweep (its src/ differs)', name), b''

    def launch(command, log_path, cwd, env):
        with open(log_path, 'w', encoding='utf-8') as log:
            process = subprocess.Popen(command, cwd=cwd, env=env, stdout=log,
                                       stderr=subprocess.STDOUT, start_new_session=True)
            return process.wait(), f'{name}/pid {process.pid}', False
    with tempfile.TemporaryDirectory(prefix='qt-sweep-') as scratch:
        directory = os.path.join(scratch, run['key'])
        row = fly_run(run, scenario_name, metrics_after, directory, root, launch)
        archive = io.BytesIO()
        with tarfile.open(fileobj=archive, mode='w:gz') as tar:
            tar.add(directory, arcname=run['key'])
        return row, archive.getvalue()


def unpack_run(archive, key, runs_dir):
    """Unpack a worker's run directory to ``runs_dir``/``key``, whole or not at all."""
    staging = os.path.join(runs_dir, f'.{key}.unpacking')
    shutil.rmtree(staging, ignore_errors=True)
    with tarfile.open(fileobj=io.BytesIO(archive), mode='r:gz') as tar:
        members = tar.getmembers()
        for member in members:
            if not (member.name == key or member.name.startswith(f'{key}/')) or \
                    '..' in member.name.split('/') or not (member.isfile() or member.isdir()):
                raise ValueError(f'run archive of {key}: unexpected member {member.name!r}')
        tar.extractall(staging, members=members)
    target = os.path.join(runs_dir, key)
    shutil.rmtree(target, ignore_errors=True)
    os.rename(os.path.join(staging, key), target)
    shutil.rmtree(staging, ignore_errors=True)


def run_sweep(sweep, out, root, workers=None, log=print, scheduler=None):
    """Fly every run of ``sweep`` not yet done in ``out``, on a local pool of ``workers`` (default
    the spec's) or, with ``scheduler`` (a Dask scheduler address), on that cluster's workers;
    write the results table. Returns 0 when every run passed, 1 when one did not (or has no
    row), 130 when interrupted."""
    client = _dask_client(scheduler) if scheduler else None  # refused before anything is written
    os.makedirs(os.path.join(out, 'runs'), exist_ok=True)
    _write_json(os.path.join(out, 'sweep.json'), {
        'name': sweep.name, 'scenario': sweep.scenario_file, 'axes': sweep.axes,
        'set': sweep.fixed, 'source': sweep.fingerprint, 'metrics_after': sweep.metrics_after,
        'runs': [{'key': r['key'], 'point': r['point']} for r in sweep.runs]})
    rows, todo = {}, []
    for run in sweep.runs:
        try:
            with open(os.path.join(out, 'runs', run['key'], 'row.json'),
                      encoding='utf-8') as stream:
                rows[run['key']] = json.load(stream)
        except (OSError, ValueError):  # not flown, or its row unreadable: fly it
            todo.append(run)
    where = f'on the Dask cluster at {scheduler}' if scheduler else \
        f'{workers or sweep.workers} at a time'
    log(f'sweep {sweep.name}: {len(sweep.runs)} runs, {len(rows)} already flown, '
        f'{len(todo)} to fly, {where}; results in {out}')

    def table():
        return [rows[r['key']] for r in sweep.runs if r['key'] in rows]

    def finished(run, row):
        rows[run['key']] = row
        point = ', '.join(f'{k}={v}' for k, v in run['point'].items())
        log(f'[{len(rows)}/{len(sweep.runs)}] {point}: {row["outcome"]}'
            f'{" (" + row["error"][:120] + ")" if row["error"] else ""}, '
            f'{row["run_wall_time"]:.0f} s, {row["worker"]}')
        write_table(out, table())

    def terminate(signal_number, frame):
        raise KeyboardInterrupt
    previous = signal.signal(signal.SIGTERM, terminate)   # a kill stops it like Ctrl-C
    try:
        if client is not None:
            with client:
                interrupted = _fly_on_cluster(todo, sweep, out, client, finished, log)
        else:
            interrupted = _fly_locally(todo, sweep, out, root, workers or sweep.workers,
                                       finished, log)
    finally:
        signal.signal(signal.SIGTERM, previous)
    write_table(out, table())
    if interrupted:
        return INTERRUPTED
    passed = len(table()) == len(sweep.runs) and all(r['outcome'] == 'passed' for r in table())
    return 0 if passed else 1


def _failed_row(run, error, worker):
    """The row of a run whose flying raised (not kept: the next start flies it again)."""
    return dict(result_row(run, None, error, None, worker, None), run_wall_time=0.0)


def _fly_locally(todo, sweep, out, root, workers, finished, log):
    """``todo`` on a local pool; ``finished(run, row)`` as each ends. True if interrupted."""
    pool = LocalPool()

    def fly(run):
        try:
            return run, fly_run(run, sweep.scenario_name, sweep.metrics_after,
                                os.path.join(out, 'runs', run['key']), root, pool.fly)
        except Exception as error:  # noqa: BLE001 - a row with the error, the sweep goes on
            return run, _failed_row(run, f'{type(error).__name__}: {error}', 'local')
    executor = ThreadPoolExecutor(max_workers=workers, thread_name_prefix='worker')
    pending = {executor.submit(fly, run) for run in todo}
    interrupted = False
    try:
        while pending:
            try:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    run, row = future.result()
                    if row is not None:
                        finished(run, row)
            except KeyboardInterrupt:
                if not interrupted:
                    log('sweep: interrupted; stopping the runs in flight (finished ones are '
                        'kept)')
                interrupted = True
                pool.interrupt()
    finally:
        if pending:  # an error escaped: stop what flies, start nothing more
            pool.interrupt()
        executor.shutdown(wait=True, cancel_futures=True)
    return interrupted


def _dask_client(scheduler):
    from distributed import Client
    try:
        return Client(scheduler, timeout=30)
    except (OSError, TimeoutError) as error:
        raise ScenarioError(f'--scheduler {scheduler}: no Dask scheduler answers there '
                            f'({error})') from None


def _fly_on_cluster(todo, sweep, out, client, finished, log):
    """``todo`` as Dask tasks of ``client``'s cluster; each result's run directory is unpacked
    under ``out``/runs. True if interrupted (runs in flight on the workers finish there, their
    results are dropped, and the next start flies them)."""
    from distributed import as_completed
    futures = {client.submit(fly_on_worker, run, sweep.scenario_name, sweep.metrics_after,
                             sweep.fingerprint, pure=False): run for run in todo}
    try:
        for future in as_completed(list(futures)):
            run = futures.pop(future)
            try:
                row, archive = future.result()
                if row is not None and archive:
                    unpack_run(archive, run['key'], os.path.join(out, 'runs'))
            except Exception as error:  # noqa: BLE001 - a lost worker, a bad archive: a row
                row = _failed_row(run, f'{type(error).__name__}: {error}', 'dask')
            future.release()  # the archive is on disk now
            if row is not None:
                finished(run, row)
    except KeyboardInterrupt:
        log('sweep: interrupted; the runs not started are cancelled (finished ones are kept)')
        client.cancel(list(futures))
        return True
    return False


def write_table(out, rows):
    """results.csv (and results.parquet when pyarrow is installed) of ``rows``."""
    columns = []
    for row in rows:
        columns += [key for key in row if key not in columns]
    path = os.path.join(out, 'results.csv')
    with open(path + '.tmp', 'w', newline='', encoding='utf-8') as stream:
        writer = csv.DictWriter(stream, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
    os.replace(path + '.tmp', path)
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        return
    pyarrow.parquet.write_table(pyarrow.Table.from_pylist(
        [{c: row.get(c) for c in columns} for row in rows]),
        os.path.join(out, 'results.parquet'))

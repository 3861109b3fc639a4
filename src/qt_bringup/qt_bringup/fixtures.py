"""Replay fixtures (``bags/fixtures/<name>/``): short recorded runs that ``tests/test_replay.py``
plays into fresh processes of their nodes (:mod:`qt_bringup.replay`).

Each fixture's ``fixture.yaml`` says how it is made and what replays it::

    scenario: hover            # a library name, or a file next to fixture.yaml
    set: [plant.duration=0.6]  # qt run --set overrides
    replay: [reference, controller, allocator, plant]

``./qt fixtures regenerate [NAME ...]`` flies each one again with ``qt run`` and replaces its
``bag/`` and ``params/``, saying which recorded topics changed: after a deliberate change of a
node's numbers, the fixtures that record it change, and the commit says so.
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile

import yaml

from qt_bringup.bag_reader import read_raw
from qt_bringup.replay import IGNORED
from qt_bringup.scenario import NODES, ScenarioError

FIELDS = {'scenario', 'set', 'replay'}


def fixtures_dir(root):
    return os.path.join(root, 'bags', 'fixtures')


def load_fixtures(root):
    """{name: {'scenario', 'set', 'replay', 'path'}} of every fixture, checked."""
    found = {}
    directory = fixtures_dir(root)
    for name in sorted(os.listdir(directory)):
        path = os.path.join(directory, name, 'fixture.yaml')
        if not os.path.isfile(path):
            continue
        with open(path, encoding='utf-8') as stream:
            spec = yaml.safe_load(stream) or {}
        unknown = set(spec) - FIELDS
        nodes = spec.get('replay') or []
        if unknown or 'scenario' not in spec or set(nodes) - set(NODES):
            raise ScenarioError(f'{path}: fields {sorted(FIELDS)} (scenario needed), replay '
                                f'of nodes {sorted(NODES)}; got {spec}')
        scenario = spec['scenario']
        local = os.path.join(directory, name, scenario)
        found[name] = {'scenario': local if os.path.isfile(local) else scenario,
                       'set': list(spec.get('set') or []), 'replay': list(nodes),
                       'path': os.path.join(directory, name)}
    return found


def changed_topics(old_bag, new_bag):
    """[(topic, what changed)] between two bags, IGNORED topics (wall-clock stamps) aside."""
    if not os.path.isdir(old_bag):
        return [('every topic', 'a new fixture')]
    old, new = read_raw(old_bag), read_raw(new_bag)
    changes = []
    for topic in sorted((set(old) | set(new)) - IGNORED):
        before, after = old.get(topic, []), new.get(topic, [])
        if before == after:
            continue
        first = next((k for k, (a, b) in enumerate(zip(before, after)) if a != b),
                     min(len(before), len(after)))
        changes.append((topic, f'{len(before)} -> {len(after)} messages, first difference '
                               f'at message {first}'))
    return changes


def _problems(out, result):
    """What went wrong in the fixture run in ``out`` ('' if nothing): a refusal, a crash of
    `qt run`, or the problems of its summary (a node died, lockstep broke)."""
    try:
        with open(os.path.join(out, 'summary.json'), encoding='utf-8') as stream:
            summary = json.load(stream)
    except OSError:
        return f'no summary (status {result.returncode}): {result.stderr[-1500:]}'
    return '; '.join(summary['problems'])


def regenerate(root, names=()):
    """Fly the fixtures called ``names`` (default: all) again and replace their bags; returns
    the exit status (1 when a run failed) after printing what changed."""
    specs = load_fixtures(root)
    unknown = set(names) - set(specs)
    if unknown:
        raise ScenarioError(f'no fixture {", ".join(sorted(unknown))}; fixtures: '
                            f'{", ".join(specs)}')
    status = 0
    for name in names or specs:
        spec = specs[name]
        with tempfile.TemporaryDirectory(prefix=f'qt-fixture-{name}-') as directory:
            out = os.path.join(directory, 'run')
            command = [sys.executable, '-m', 'qt_bringup.cli', 'run', spec['scenario'],
                       '--out', out]
            for item in spec['set']:
                command += ['--set', item]
            result = subprocess.run(command, cwd=root, capture_output=True, text=True)
            problems = _problems(out, result)
            if problems:  # its criteria need not hold (a shortened run cannot judge them)
                print(f'{name}: the run had problems, fixture kept: {problems}')
                status = 1
                continue
            changes = changed_topics(os.path.join(spec['path'], 'bag'),
                                     os.path.join(out, 'bag'))
            for part in ('bag', 'params'):
                shutil.rmtree(os.path.join(spec['path'], part), ignore_errors=True)
                shutil.copytree(os.path.join(out, part), os.path.join(spec['path'], part))
        print(f'{name}: ' + ('unchanged' if not changes else 'changed: ' + '; '.join(
            f'{topic} ({what})' for topic, what in changes)))
    return status

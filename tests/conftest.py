"""Test set-up: an own ROS domain per test run, localhost-only discovery, the built workspace."""
import os
import shutil

import pytest

from qt_bringup.domains import DomainClaim

# Each test process talks on a ROS domain it claims (held until it ends), so that it never
# cross-talks with another test process or a `qt run`; the runs it starts use it too. Always
# claimed, never taken from ROS_DOMAIN_ID: pytest-xdist's workers inherit the environment of
# the process that started them, which set it to its own.
SUITE_DOMAIN = DomainClaim(environ={})
os.environ['ROS_DOMAIN_ID'] = str(SUITE_DOMAIN.id)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# A thesis claim that one law or allocation does better than another is taken to hold when it
# does better by at least 5 %: the thesis's tables and figures show clear differences, and a
# strict xfail must not turn on a difference in the fifth digit.
CLEAR_MARGIN = 0.05

if not os.environ.get('AMENT_PREFIX_PATH', '').count('install/qt_msgs'):
    raise pytest.UsageError('run the tests with ./qt test (it builds and sources the workspace)')


@pytest.fixture
def run_dir(tmp_path):
    """A fresh directory for one run's output."""
    yield tmp_path / 'run'
    shutil.rmtree(tmp_path / 'run', ignore_errors=True)


def installed(package, executable):
    """Path of a node's installed executable, where `ros2 run` looks for it."""
    from ament_index_python.packages import get_package_prefix
    return os.path.join(get_package_prefix(package), 'lib', package, executable)


@pytest.fixture
def ros_node():
    """An rclpy probe node with its own context and executor: (node, executor)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('test_probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield node, executor
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


@pytest.fixture
def start_node():
    """start(package, executable, *ros_args) starts an installed node; all end with the test."""
    import subprocess
    processes = []

    def start(package, executable, *ros_args):
        process = subprocess.Popen([installed(package, executable), '--ros-args', *ros_args],
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        processes.append(process)
        return process
    yield start
    for process in processes:  # a node that does not stop would cross-talk with later tests
        process.terminate()
        try:
            process.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.communicate()
            raise


def spin_until(executor, condition, timeout=20.0):
    """Spin until ``condition()`` holds or ``timeout`` [s] passes; returns the condition."""
    import time
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    return condition()


def qt_run(*args, timeout=600, env=None, own_domain=False):
    """Run `qt run ...` (the bring-up CLI) to completion, with ``env`` added to the
    environment (``own_domain``: without the suite's ROS_DOMAIN_ID, so that the run claims a
    domain of its own); returns the CompletedProcess.

    Past ``timeout`` [s] the run is interrupted as a user would (SIGINT: the CLI stops its
    nodes, which run in their own sessions, so none is left to disturb the next run), then
    TimeoutExpired is raised.
    """
    import signal
    import subprocess
    import sys
    command = [sys.executable, '-m', 'qt_bringup.cli', 'run', *args]
    environment = dict(os.environ, **(env or {}))
    if own_domain:
        del environment['ROS_DOMAIN_ID']
    with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          cwd=ROOT, env=environment) as process:
        try:
            stdout, stderr = process.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            process.send_signal(signal.SIGINT)
            try:
                process.communicate(timeout=60)
            except subprocess.TimeoutExpired:
                process.kill()
            raise
    return subprocess.CompletedProcess(command, process.returncode, stdout, stderr)


# `qt run`s flown at once by qt_runs: two in a test process of its own (a graph takes about 1.4
# cores), one on each pytest-xdist worker, whose workers already share the cores (two pairs on
# two cores made the suite slower than one process flying pairs).
FLIGHTS_AT_ONCE = 1 if os.environ.get('PYTEST_XDIST_WORKER') else 2


def qt_runs(*runs, parallel=FLIGHTS_AT_ONCE):
    """Several `qt run`s (each an argument tuple), ``parallel`` at a time, each on a ROS
    domain of its own: lockstep makes their bags what they would be alone. Returns their
    CompletedProcesses in order."""
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(max_workers=parallel) as pool:
        return list(pool.map(lambda args: qt_run(*args, own_domain=True), runs))


def pids_with(text):
    """PIDs of the live processes whose command line contains ``text``."""
    found = []
    for pid in filter(str.isdigit, os.listdir('/proc')):
        try:
            with open(f'/proc/{pid}/cmdline', 'rb') as stream:
                if text.encode() in stream.read():
                    found.append(int(pid))
        except OSError:
            continue
    return found


def kill_node_when(run, marker, ready, timeout=300.0, signal_number=None):
    """Once ``ready()`` holds, send ``signal_number`` (default SIGKILL) to the one process
    whose command line contains ``marker`` (a run's ``params/<node>.yaml``) while ``run`` (a
    `qt run` Popen) flies; return the run's output. A run still going when the test fails is
    interrupted as a user would."""
    import signal
    import time
    deadline = time.monotonic() + timeout
    try:
        while not ready():
            assert run.poll() is None, run.communicate()[0][-3000:]
            assert time.monotonic() < deadline, 'the run never got there'
            time.sleep(0.02)
        pids = pids_with(marker)
        assert len(pids) == 1, pids
        os.kill(pids[0], signal.SIGKILL if signal_number is None else signal_number)
        return run.communicate(timeout=600)[0]
    finally:
        if run.poll() is None:
            run.send_signal(signal.SIGINT)
            run.communicate(timeout=60)


def pytest_addoption(parser):
    parser.addoption('--opt-in', action='store_true',
                     help='also run the tests marked opt_in (long: soak, many flights)')


def pytest_configure(config):
    config.addinivalue_line('filterwarnings', 'ignore::DeprecationWarning:lark.*')
    config.addinivalue_line('markers', 'opt_in: a long test (soak, many flights), run only with '
                                       '--opt-in: `./qt test --opt-in -m opt_in`')
    config.addinivalue_line('markers', 'alone: a flight that depends on the wall clock (real time, '
                                       'or a kill timed by a probe); `./qt test` runs these after '
                                       'the others, with nothing else running')


# The files with the longest flights (`--durations`, 2026-12-22), run first so that the
# pytest-xdist workers, which take a file each in this order, end together.
LONG_FILES = ('test_sweep.py', 'test_pursuit_demo.py', 'test_ch5_scenarios.py',
              'test_qp_scenarios.py', 'test_mpc_scenarios.py', 'test_ch3_scenarios.py',
              'test_vision_scenario.py', 'test_observer_scenarios.py', 'test_hover_run.py',
              'test_world_scenarios.py')


def pytest_collection_modifyitems(config, items):
    rank = {name: index for index, name in enumerate(LONG_FILES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(LONG_FILES)))  # stable
    if config.getoption('--opt-in'):
        return
    skip = pytest.mark.skip(reason='opt-in (long): run with ./qt test --opt-in')
    for item in items:
        if 'opt_in' in item.keywords:
            item.add_marker(skip)

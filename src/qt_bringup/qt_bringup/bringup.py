"""Launch-free bring-up: start a scenario's nodes and the recorder, fly, stop, summarize.

Every node is its own process, started from its installed executable (where ``ros2 run``
looks) with its package's parameter file and the run's own. The bring-up waits until the graph
is complete and the recorder subscribes to every topic, sends START on ``sim/events``, waits
until the plant reports the scenario's duration reached, stops the nodes (the recorder last, so
that it drains), and writes ``summary.json`` beside the bag. ``Run(..., record=False)`` starts
no recorder (for benchmarks); the wall time from START to finished is kept in
``Run.flight_wall_time``. The graph (each topic's publishing and subscribing nodes, as seen at
START and at the end of the flight, merged: discovery of the nodes' own endpoints may still run
at START) goes into the summary as ``graph``: who read what, e.g. that only the plant and the
recorder read ``/target/odom`` in a camera-only pursuit.

A node that dies fails the run. Normally it also ends the flight at once; the nodes named in
the environment variable ``QT_RUN_FLY_ON_DEATH`` (comma-separated, e.g. ``controller``, for
tests of what the others do without it) instead have their death recorded in the summary's
problems while the flight goes on to the scenario's duration. So has the recorder always: a
bag it did not close is recovered when the run ends (``qt_bringup.bag_recover``).
"""
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import rclpy
import yaml
from ament_index_python.packages import get_package_prefix
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from qt_common import qos
from qt_common.lockstep import LOCKSTEP_BROKEN
from qt_common.node_main import DEADLOCKED, DELIVERED, DUMP_SIGNAL, STOP_SIGNALS
from qt_common.shared_memory import remove_segments
from qt_msgs.msg import SimEvent, SimStatus, SupervisorState
from qt_bringup.bag_recover import recover
from qt_bringup.domains import DomainClaim
from qt_bringup.progress import Progress
from qt_bringup.run_parameters import parameter_files, run_parameters
from qt_bringup.scenario import NODES
from qt_bringup.scheduling import FLIGHT_PRIORITY, fifo_prefix, policy_of
from qt_bringup.summary import summarize

RECORDER = ('qt_bringup', 'recorder')
GRAPH_TIMEOUT = 60.0      # [s] wall time for every node to come up
STOP_TIMEOUT = 10.0       # [s] wall time for a node to exit after SIGINT
STACK_DUMP_WAIT = 1.0     # [s] for a node that did not stop to write its stacks to its log
GDB_TIMEOUT = 30.0        # [s] for gdb to write a hung node's native stacks
RECORDER_TIMEOUT = 60.0   # [s] wall time for the recorder to drain and close the bag
MIN_REAL_TIME_FACTOR = 0.02  # a lockstep run slower than this is considered hung


class RunError(RuntimeError):
    """The run could not be carried out (a node died, the graph never came up...)."""


def executable(package, name):
    path = os.path.join(get_package_prefix(package), 'lib', package, name)
    if not os.access(path, os.X_OK):
        raise RunError(f'{path} is missing: is the workspace built (./qt setup)?')
    return path


def parse_overrides(items):
    """{node: {param: value}} from ``NODE.PARAM=VALUE`` strings (values read as YAML)."""
    overrides = {}
    for item in items:
        key, sep, value = item.partition('=')
        node, dot, param = key.partition('.')
        if not sep or not dot or not node or not param:
            raise ValueError(f'--set {item!r}: expected NODE.PARAM=VALUE, e.g. allocator.mode=clip')
        if node not in NODES:
            raise ValueError(f'--set {item!r}: unknown node {node!r}; nodes: {sorted(NODES)}')
        parsed = yaml.safe_load(value)
        if isinstance(parsed, dict) or (isinstance(parsed, list) and
                                        any(isinstance(v, (dict, list)) for v in parsed)):
            parsed = value  # structured values travel as YAML text (e.g. plant.schedule)
        overrides.setdefault(node, {})[param] = parsed
    return overrides


def unclean_stop(name, status, process, timeout=STOP_TIMEOUT):
    """('problems' or 'warnings', text) for node ``name`` that did not exit 0 when stopped:
    ``status`` None when the bring-up killed it after ``timeout``. A warning when it was
    killed (by its own watchdog or the bring-up) after its log said every message it
    published was acknowledged (``node_main.DELIVERED``): Fast DDS 2.14.5's deadlock deleting
    the participant (``node_main.end_if_stuck``), and the run lost nothing. ``process``: its
    :class:`NodeProcess` (the log, the stacks it wrote)."""
    with open(process.log_path, encoding='utf-8', errors='replace') as stream:
        delivered = any(DELIVERED in line for line in stream)
    if delivered and status in (None, -signal.SIGKILL):
        by = 'its watchdog' if status else f'the bring-up after {timeout:g} s'
        return 'warnings', (f'{name} was killed by {by} after {DELIVERED}, in its DDS '
                            f'participant\'s deletion ({DEADLOCKED}, Fast DDS 2.14.5): '
                            f'nothing was lost')
    if status is None:
        return 'problems', (f'{name} did not stop within {timeout:g} s: killed; its native '
                            f'stacks are at the end of {process.log_path}; its Python '
                            f'stacks:\n{process.python_stacks()}')
    return 'problems', f'{name} exited with status {status} when stopped\n{process.tail()}'


class NodeProcess:
    """One node of the run: its process and its log file."""

    def __init__(self, name, package, exe, param_files, log_dir, env, prefix=()):
        self.name = name
        self.log_path = os.path.join(log_dir, f'{name}.log')
        command = [*prefix, executable(package, exe), '--ros-args', '-r', f'__node:={name}']
        for path in param_files:
            command += ['--params-file', path]
        self.log = open(self.log_path, 'w', encoding='utf-8')
        # The node starts with SIGINT and SIGTERM blocked (a child inherits the mask) and
        # unblocks them once its handlers are in place (node_main.StopRequest): a stop asked
        # for while it still imports waits for it, instead of killing it half way (status -2)
        # or being swallowed by an import (the node then flew on until killed).
        unblocked = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        try:
            self.process = subprocess.Popen(command, stdout=self.log, stderr=subprocess.STDOUT,
                                            stdin=subprocess.DEVNULL, env=env,
                                            start_new_session=True)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, unblocked)
        self.interrupted = False

    def poll(self):
        return self.process.poll()

    def interrupt(self):
        """SIGINT, once, if it still runs (a second one would cut its clean stop short)."""
        if not self.interrupted and self.process.poll() is None:
            self.interrupted = True
            self.process.send_signal(signal.SIGINT)

    def stop(self, timeout):
        """SIGINT, then SIGKILL after ``timeout``; returns the exit status (None if killed).

        Before the kill the node is asked to write its threads' Python stacks into its log
        (``qt_common.node_main.DUMP_SIGNAL``), and their native stacks are appended when gdb
        is installed, so the log says where it hung.
        """
        self.interrupt()
        try:
            self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.process.send_signal(DUMP_SIGNAL)
            time.sleep(STACK_DUMP_WAIT)
            self.append_native_stacks()
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait()
            self.log.close()
            return None
        self.log.close()
        return self.process.returncode

    def append_native_stacks(self):
        """Append gdb's backtrace of every thread of the process to its log, if gdb exists."""
        gdb = shutil.which('gdb')
        if gdb is None:
            return
        self.log.write('--- native stacks (gdb):\n')
        self.log.flush()
        try:
            subprocess.run([gdb, '-p', str(self.process.pid), '-batch', '-ex',
                            'thread apply all bt'], stdout=self.log, stderr=subprocess.STDOUT,
                           stdin=subprocess.DEVNULL, timeout=GDB_TIMEOUT, check=False)
        except subprocess.TimeoutExpired:
            self.log.write(f'gdb gave no stacks within {GDB_TIMEOUT:g} s\n')

    def python_stacks(self):
        """The Python stacks the node wrote on DUMP_SIGNAL (faulthandler's format), or ''."""
        with open(self.log_path, encoding='utf-8', errors='replace') as stream:
            text = stream.read().split('--- native stacks')[0]
        starts = [i for i in (text.find('Current thread 0x'), text.find('Thread 0x')) if i >= 0]
        return text[min(starts):] if starts else '(none: a stopped process cannot write them)\n'

    def tail(self, lines=15):
        with open(self.log_path, encoding='utf-8', errors='replace') as stream:
            return ''.join(stream.readlines()[-lines:])


class Run:
    """A scenario run: processes, graph checks, the START event, monitoring, shutdown."""

    def __init__(self, scenario, out_dir, realtime=False, overrides=None, record=True,
                 strict_realtime=False, priority=FLIGHT_PRIORITY, live=None):
        self.scenario = scenario
        self.out_dir = out_dir
        self.realtime = realtime
        self.strict_realtime = strict_realtime
        self.priority = priority  # SCHED_FIFO of the flight nodes in real time (0: normal)
        self.scheduling = None    # {node: its scheduling policy} of a real-time run
        self.overrides = overrides or {}
        self.record = record
        self.live = live  # (host, port) of the recorder's Foxglove live view, or None
        self.processes = {}
        self.status = None
        self.flight_wall_time = None  # [s] wall time from START to the plant's finished
        self.graph = {}  # {topic: {'publishers': [node], 'subscribers': [node]}}
        self.interrupted = False
        self.problems = []
        self.warnings = []
        # the recorder's death never ends a flight: its bag is recovered at the end
        self.fly_on_death = {'recorder'} | {
            name.strip() for name in os.environ.get('QT_RUN_FLY_ON_DEATH', '').split(',')
            if name.strip()}
        self.reported_dead = set()
        self.domain_id = None  # the ROS domain of the run (set by execute)

    # -- set-up ------------------------------------------------------------------------

    def write_parameters(self):
        """One parameter file per node in ``<out>/params``; returns {node: [files]}."""
        params_dir = os.path.join(self.out_dir, 'params')
        os.makedirs(params_dir, exist_ok=True)
        parameters = run_parameters(self.scenario, self.overrides, self.realtime)
        self.scenario['duration'] = float(parameters['plant']['duration'])
        return {node: parameter_files(node, params, params_dir)
                for node, params in parameters.items()}

    def node_environment(self, log_dir):
        """The environment of the run's processes: its ROS domain, unbuffered output."""
        return dict(os.environ, PYTHONUNBUFFERED='1', ROS_LOG_DIR=os.path.join(log_dir, 'ros'),
                    ROS_DOMAIN_ID=str(self.domain_id))

    def start(self):
        log_dir = os.path.join(self.out_dir, 'logs')
        os.makedirs(log_dir, exist_ok=True)
        env = self.node_environment(log_dir)
        files = self.write_parameters()
        bag_dir = None
        if self.record:
            bag_dir = self.bag_dir = os.path.join(self.out_dir, 'bag')
            recorder_params = os.path.join(self.out_dir, 'params', 'recorder.yaml')
            params = {'output_dir': bag_dir}
            if self.live:
                params['live_host'], params['live_port'] = self.live
            with open(recorder_params, 'w', encoding='utf-8') as stream:
                yaml.safe_dump({'recorder': {'ros__parameters': params}}, stream)
            self.processes['recorder'] = NodeProcess('recorder', *RECORDER, [recorder_params],
                                                     log_dir, env)
        prefix = []
        if self.realtime and self.priority:  # flight nodes under SCHED_FIFO (qt_bringup.scheduling)
            prefix, why_not = fifo_prefix(self.priority)
            if why_not:
                self.warnings.append(f'the flight nodes ran at normal priority: {why_not}')
        for node, param_files in files.items():
            package, exe = NODES[node]
            self.processes[node] = NodeProcess(node, package, exe, param_files, log_dir, env,
                                               prefix)
        return bag_dir

    def dead_nodes(self):
        return {name: p.poll() for name, p in self.processes.items() if p.poll() is not None}

    def check_alive(self, flying=False):
        dead = self.dead_nodes()
        if flying:  # a death the flight goes on without: record it once
            for name in sorted(set(dead) & self.fly_on_death - self.reported_dead):
                self.reported_dead.add(name)
                self.problems.append(f'{name} died during the run (exit status {dead[name]}); '
                                     f'the flight went on without it\n'
                                     f'{self.processes[name].tail()}')
            dead = {name: status for name, status in dead.items()
                    if name not in self.fly_on_death}
        if dead:
            details = '\n'.join(f'--- {name} exited with status {status}; last lines of its log:\n'
                                f'{self.processes[name].tail()}' for name, status in dead.items())
            raise RunError(f'node(s) {sorted(dead)} died during the run\n{details}')

    def graph_ready(self, node):
        """All nodes are up, and the recorder (if any) subscribes to every published topic."""
        names = {name for name, _ in node.get_node_names_and_namespaces()}
        if not set(self.processes) <= names:
            return False
        if not self.record:
            return True
        for topic, _ in node.get_topic_names_and_types():
            if topic in ('/rosout', '/parameter_events') or not node.get_publishers_info_by_topic(topic):
                continue
            subscribers = {i.node_name for i in node.get_subscriptions_info_by_topic(topic)}
            if 'recorder' not in subscribers:
                return False
        return True

    def see_graph(self, node):
        """Add each topic's publishing and subscribing nodes (the run's, not the bring-up's
        own; /rosout and /parameter_events left out) to ``self.graph``."""
        own = node.get_name()
        for topic, _ in node.get_topic_names_and_types():
            if topic in ('/rosout', '/parameter_events'):
                continue
            seen = self.graph.setdefault(topic, {'publishers': [], 'subscribers': []})
            for role, infos in (('publishers', node.get_publishers_info_by_topic),
                                ('subscribers', node.get_subscriptions_info_by_topic)):
                seen[role] = sorted(set(seen[role]) | {i.node_name for i in infos(topic)} - {own})
        self.graph = dict(sorted(self.graph.items()))

    # -- the run -----------------------------------------------------------------------

    def fly(self, node, executor):
        """Wait for the graph, START, wait for the duration; sets ``self.status``."""
        deadline = time.monotonic() + GRAPH_TIMEOUT
        stable_since = None
        while stable_since is None or time.monotonic() - stable_since < 0.5:
            self.check_alive()
            if self.interrupted:
                return
            if time.monotonic() > deadline:
                raise RunError(f'the graph did not come up within {GRAPH_TIMEOUT:g} s')
            executor.spin_once(timeout_sec=0.05)
            if not self.graph_ready(node):
                stable_since = None
            elif stable_since is None:
                stable_since = time.monotonic()
        self.see_graph(node)
        if self.realtime:
            self.scheduling = {name: policy_of(process.process.pid)
                               for name, process in self.processes.items()}
        start = SimEvent(kind=SimEvent.START)
        self.start_publisher.publish(start)
        started = time.monotonic()
        duration = self.scenario['duration']
        wall_limit = time.monotonic() + 30.0 + duration / MIN_REAL_TIME_FACTOR
        last_step, last_progress = -1, time.monotonic()
        while not (self.status is not None and self.status.finished):
            self.check_alive(flying=True)
            if self.interrupted:
                return
            executor.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if self.status is not None and self.status.step != last_step:
                last_step, last_progress = self.status.step, now
            if now > wall_limit or now - last_progress > 30.0:
                raise RunError(f'the simulation stopped advancing at step {last_step}')
        self.flight_wall_time = time.monotonic() - started
        self.see_graph(node)

    def execute(self):
        """Run the scenario on a ROS domain of its own (:mod:`qt_bringup.domains`); returns the
        summary dict (also written to summary.json)."""
        with DomainClaim() as domain:
            self.domain_id = domain.id
            return self._execute()

    def _execute(self):
        os.makedirs(self.out_dir, exist_ok=True)
        previous = {sig: signal.signal(sig, self.on_signal)
                    for sig in (signal.SIGINT, signal.SIGTERM)}
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=self.domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node('bringup', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        node.create_subscription(SimStatus, 'sim/status', self.on_status, qos.LATCHED)
        self.progress = Progress(sys.stderr, self.scenario['name'], self.scenario['duration'])
        if self.progress.enabled and 'observer' in self.scenario.get('nodes', {}):
            node.create_subscription(SupervisorState, 'supervisor/state',
                                     self.progress.supervisor, qos.LOCKSTEP)
        self.start_publisher = node.create_publisher(SimEvent, 'sim/events', qos.LATCHED)
        bag_dir = None
        wall_start = time.monotonic()
        try:
            bag_dir = self.start()
            self.fly(node, executor)
        except RunError as error:
            self.problems.append(str(error))
        finally:
            self.shutdown()
            self.progress.close()
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=context)
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        if not self.realtime:
            self.problems += self.lockstep_breaks()
        summary = summarize(self.scenario, bag_dir, problems=self.problems,
                            warnings=self.warnings,
                            interrupted=self.interrupted, lockstep=not self.realtime,
                            wall_time=time.monotonic() - wall_start,
                            strict_realtime=self.strict_realtime)
        summary['ros_domain_id'] = self.domain_id
        if self.scheduling is not None and 'realtime' in summary:
            summary['realtime']['scheduling'] = self.scheduling
        if self.flight_wall_time is not None:  # START to finished: the real-time factor's wall
            summary['flight_wall_time'] = round(self.flight_wall_time, 3)
        if self.graph:
            summary['graph'] = self.graph
        with open(os.path.join(self.out_dir, 'summary.json'), 'w', encoding='utf-8') as stream:
            json.dump(summary, stream, indent=2)
        return summary

    def lockstep_breaks(self):
        """A problem for each node whose log says it went on without an input (wall clock)."""
        problems = []
        for name, process in self.processes.items():
            try:
                with open(process.log_path, encoding='utf-8', errors='replace') as stream:
                    line = next((line for line in stream if LOCKSTEP_BROKEN in line), None)
            except OSError:
                continue
            if line is not None:
                problems.append(f'{name} went on without an input (its wall-clock timeout, or '
                                f'its publisher lost), so this run depends on timing: '
                                f'{line.strip()}')
        return problems

    def on_signal(self, signum, frame):
        self.interrupted = True

    def on_status(self, msg):
        self.status = msg
        self.progress.status(msg)

    def shutdown(self):
        """Stop every node (the recorder last, after it drained); nothing is left behind
        (the shared-memory segments of killed nodes are removed,
        ``qt_common.shared_memory``).

        The nodes are interrupted together; each waits until its messages are delivered
        before it exits (``qt_common.node_main``), so the recorder, still running, gets them.
        """
        nodes = {name: process for name, process in self.processes.items() if name != 'recorder'}
        died_before = {name for name, process in nodes.items() if process.poll() is not None}
        for process in nodes.values():
            process.interrupt()
        for name, process in nodes.items():
            status = process.stop(STOP_TIMEOUT)
            if status is None or (status != 0 and name not in died_before):
                kind, text = unclean_stop(name, status, process)
                getattr(self, kind).append(text)
        recorder = self.processes.get('recorder')
        if recorder is not None:
            status = recorder.stop(RECORDER_TIMEOUT)
            if status is None or (status != 0 and 'recorder' not in self.reported_dead):
                kind, text = unclean_stop('recorder', status, recorder, RECORDER_TIMEOUT)
                getattr(self, kind).append(text)
            if os.path.isdir(self.bag_dir) and \
                    not os.path.isfile(os.path.join(self.bag_dir, 'metadata.yaml')):
                count = recover(self.bag_dir)
                self.problems.append(f'the bag was not closed by its recorder; recovered '
                                     f'{count} messages, up to its last complete chunk')
        remove_segments()  # left by this run's killed nodes, or any run's before

"""The benchmarks behind ``./qt bench [NAME]``: one JSON document on stdout.

- ``hover_graph_rtf``: the real-time factor (simulated time / wall time, from the START
  sim/event to the plant's finished sim/status; process start-up excluded) of the hover graph
  in lockstep, without the recorder and with it, of the ``ch5_loe40_hover`` graph (observer in
  the chain) recorded, and in the same invocation, interleaved, the same number of steps
  through a chain of four ``relay`` processes that only pass the same messages on with the
  same QoS: ``relay_floor_typed`` (typed messages in the loop as it was before the codecs, a
  fixed yardstick) and ``relay_floor_raw`` (the nodes' codec path). Each kind also reports the
  CPU time per step of each of its processes, which other load on the machine disturbs less
  than the wall time.
- ``realtime_latency``: the hover graph on the wall clock, recorded, 60 s at 500 Hz and at
  200 Hz with the flight nodes under SCHED_FIFO, and at 500 Hz with normal scheduling: the
  chain latency odom -> motors/command (median, p99, max), the share of steps answered within
  the period and the steps the plant integrated with a stale command.
- ``dds_round_trip``: publish-to-receive round trip of a small message between this process
  and an ``echo`` relay process, measured on a kept rcl wait set, against the same loop between
  two nodes of one process.
- ``peer_circle``: RotorPy's SE3 controller (in an environment of its own, made on first use)
  and each of this stack's laws with and without the UDE on RotorPy's circle task
  (``qt_bringup/peer.py``): RMSE, largest error and steps/s of both sides.
- ``physics_steps``: RK4 steps/s of the plant's dynamics core (``benchmarks/bench_dynamics.py``).

Every figure is a median of repeats with its unit and the machine it was measured on; nothing
is asserted about speed. Other load on the machine lowers the wall-time figures: the 1-minute
load average is reported beside them. A benchmark that fails is reported in the JSON as
``error`` and makes the exit status 1.
"""
import functools
import importlib.util
import json
import math
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
import traceback

import rclpy
import yaml
from rclpy import _rclpy_pybind11 as _rclpy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Header

from qt_common import qos
from qt_bringup.bringup import NodeProcess, Run, STOP_TIMEOUT
from qt_bringup.peer import bench_peer_circle
from qt_bringup.scenario import load_scenario
from qt_bringup.scheduling import FLIGHT_PRIORITY

RELAY = ('qt_bringup', 'relay')
CHAIN = ('plant', 'reference', 'controller', 'allocator')


def machine_context():
    """Where a figure was measured."""
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    return {
        'python': platform.python_version(),
        'implementation': platform.python_implementation(),
        'machine': platform.machine(),
        'cores': os.cpu_count(),
        'usable_cores': usable,
        'load_average_1min': round(os.getloadavg()[0], 2),
        'rmw': _rmw_identifier(),
    }


def _rmw_identifier():
    try:
        from rclpy.utilities import get_rmw_implementation_identifier
        return get_rmw_implementation_identifier()
    except Exception:  # noqa: BLE001 - context only
        return os.environ.get('RMW_IMPLEMENTATION', 'default')


def _summary_of(values, digits=3):
    return {'median': round(statistics.median(values), digits),
            'all': [round(v, digits) for v in values]}


# -- hover graph and relay floor -------------------------------------------------------------

class RelayChainRun(Run):
    """A :class:`Run` of four ``relay`` processes (plant, reference, controller, allocator)
    doing ``steps`` lockstep steps, without the recorder: the floor of the real graph, on
    ``message_path`` (see the relay node)."""

    def __init__(self, steps, out_dir, control_rate=500.0, message_path='codec'):
        scenario = {'name': 'relay_chain', 'seed': 0, 'duration': steps / control_rate,
                    'success': {}}
        super().__init__(scenario, out_dir, record=False)
        self.steps = steps
        self.control_rate = control_rate
        self.message_path = message_path

    def start(self):
        log_dir = os.path.join(self.out_dir, 'logs')
        params_dir = os.path.join(self.out_dir, 'params')
        os.makedirs(log_dir, exist_ok=True)
        os.makedirs(params_dir, exist_ok=True)
        env = self.node_environment(log_dir)
        for role in CHAIN:
            params = {'role': role, 'message_path': self.message_path}
            if role == 'plant':
                params.update(steps=self.steps, control_rate=self.control_rate)
            elif role == 'controller':
                params['control_rate'] = self.control_rate
            path = os.path.join(params_dir, f'{role}.yaml')
            with open(path, 'w', encoding='utf-8') as stream:
                yaml.safe_dump({role: {'ros__parameters': params}}, stream)
            self.processes[role] = NodeProcess(role, *RELAY, [path], log_dir, env)
        return None


def _cpu_seconds(pid):
    """User + system CPU time [s] of process ``pid`` so far (all its threads)."""
    with open(f'/proc/{pid}/stat', encoding='ascii') as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


class _CpuAccounting:
    """Mixin for a :class:`Run`: ``flight_cpu`` = {node: CPU time [s] from START to finished}.

    The snapshot at START is the one taken when the graph was last found ready, just before
    START is sent. Less sensitive to other load on the machine than the wall time.
    """

    flight_cpu = None
    _cpu_at_start = None

    def _cpu(self):
        try:
            return {name: _cpu_seconds(p.process.pid) for name, p in self.processes.items()}
        except (OSError, ValueError, IndexError):  # no /proc: no CPU figures
            return None

    def graph_ready(self, node):
        ready = super().graph_ready(node)
        if ready:
            self._cpu_at_start = self._cpu()
        return ready

    def fly(self, node, executor):
        super().fly(node, executor)
        end = self._cpu()
        if self.flight_wall_time is not None and end and self._cpu_at_start:
            self.flight_cpu = {name: end[name] - self._cpu_at_start[name] for name in end}


class _MeasuredRun(_CpuAccounting, Run):
    pass


class _MeasuredRelayChainRun(_CpuAccounting, RelayChainRun):
    pass


def _timed_flight(run, steps):
    """Execute ``run``; its wall time START -> finished [s], or RuntimeError saying why not."""
    summary = run.execute()
    problems = list(summary['problems'])
    status = run.status
    if run.flight_wall_time is None:
        problems.append('the run did not reach finished')
    elif status is None or status.step != steps:
        problems.append(f'finished after {status.step if status else None} steps, '
                        f'expected {steps}')
    elif status.command_timeouts:
        problems.append(f'{status.command_timeouts} lockstep command timeouts')
    if problems:
        raise RuntimeError(f'{summary["scenario"]} run in {run.out_dir} failed: '
                           + '; '.join(problems))
    return run.flight_wall_time


def bench_hover_graph_rtf(repeats=3, duration=5.0):
    """Real-time factor and CPU per step of the graphs (hover without and with the recorder,
    ``ch5_loe40_hover`` recorded: the observer in the chain) and of the two relay floors.

    The kinds of run are interleaved within each repeat, so that a change of machine load
    falls on all of them alike.
    """
    hover = load_scenario('hover')
    loe40 = load_scenario('ch5_loe40_hover')
    control_rate = hover['control_rate']
    steps = round(duration * control_rate)
    kinds = {
        'relay_floor_typed': lambda out: _MeasuredRelayChainRun(steps, out, control_rate,
                                                                'typed'),
        'relay_floor_raw': lambda out: _MeasuredRelayChainRun(steps, out, control_rate,
                                                              'codec'),
        'hover_graph': lambda out: _MeasuredRun(dict(hover, duration=duration), out,
                                                record=False),
        'hover_graph_recorded': lambda out: _MeasuredRun(dict(hover, duration=duration), out,
                                                         record=True),
        'loe40_graph_recorded': lambda out: _MeasuredRun(dict(loe40, duration=duration), out,
                                                         record=True),
    }
    walls = {kind: [] for kind in kinds}
    cpus = {kind: [] for kind in kinds}
    for _ in range(repeats):
        for kind, make in kinds.items():
            out = tempfile.mkdtemp(prefix=f'qt-bench-{kind}-')
            run = make(out)
            walls[kind].append(_timed_flight(run, steps))  # a failed run's directory stays
            if run.flight_cpu is not None:
                cpus[kind].append(run.flight_cpu)
            shutil.rmtree(out, ignore_errors=True)
    result = {
        'unit': 'rtf: simulated s / wall s (real-time factor); steps_per_s = rtf * control_rate',
        'measured': 'wall time from the START sim/event sent to the finished sim/status '
                    'received by the bring-up; process start-up and shutdown excluded',
        'scenarios': {'hover_graph': hover['name'], 'loe40_graph_recorded': loe40['name']},
        'mode': 'lockstep',
        'message_path': os.environ.get('QT_MESSAGE_PATH', 'codec'),
        'control_rate_hz': control_rate,
        'simulated_s_per_repeat': duration,
        'steps_per_repeat': steps,
        'repeats': repeats,
        'floors': {
            'relay_floor_typed': 'chain of 4 relay processes (plant, reference, controller, '
                                 'allocator), same topics and QoS, typed messages, the loop as '
                                 'it was before the codecs (qt_bringup/frozen_loop.py): fixed',
            'relay_floor_raw': 'the same chain on the nodes\' path: codecs and spin_lean',
        },
        'cpu_unit': 'µs of CPU (user + system, all threads) per step and process, START to '
                    'finished, /proc resolution 10 ms',
    }
    for kind, values in walls.items():
        rtf = [duration / wall for wall in values]
        result[kind] = dict(rtf=_summary_of(rtf),
                            steps_per_s_median=round(statistics.median(rtf) * control_rate, 1))
        if cpus[kind]:
            per_step = {name: round(statistics.median(c[name] for c in cpus[kind]) / steps * 1e6)
                        for name in cpus[kind][0]}
            per_step['all_processes'] = round(statistics.median(
                sum(c.values()) for c in cpus[kind]) / steps * 1e6)
            result[kind]['cpu_us_per_step_median'] = per_step
    floor = result['relay_floor_typed']['rtf']['median']
    result['over_relay_floor_typed'] = {
        kind: round(result[kind]['rtf']['median'] / floor, 3) for kind in kinds
        if kind != 'relay_floor_typed'}
    result['context'] = machine_context()
    return result


# -- real time -------------------------------------------------------------------------------

def bench_realtime_latency(duration=60.0, rates=(500.0, 200.0)):
    """The hover graph on the wall clock, recorded, at each control rate with the flight
    nodes under SCHED_FIFO (``qt_bringup.scheduling``), and at the first rate with normal
    scheduling: the summary's ``realtime`` figures (chain latency odom -> motors/command from
    the recorder's receive times, share of steps answered within the period, stale commands,
    the scheduling each node had)."""
    result = {'unit': 'ms (latency), share of steps (answered_within_period)',
              'measured': 'odom -> motors/command of the same stamp, both as received by the '
                          'recorder; a step is answered within the period when its command '
                          'came less than one period after its odom',
              'scenario': 'hover', 'simulated_s': duration}
    for rate, priority, name in [(rate, FLIGHT_PRIORITY, f'{rate:g}_hz') for rate in rates] + \
            [(rates[0], 0, f'{rates[0]:g}_hz_normal_scheduling')]:
        out = tempfile.mkdtemp(prefix='qt-bench-realtime-')
        scenario = dict(load_scenario('hover'), duration=duration, control_rate=rate)
        summary = Run(scenario, out, realtime=True, priority=priority).execute()
        if summary['problems'] or 'realtime' not in summary:
            raise RuntimeError(f'real-time run at {rate:g} Hz in {out} failed: '
                               + '; '.join(summary['problems']))
        result[name] = dict(summary['realtime'], warnings=summary['warnings'])
        shutil.rmtree(out, ignore_errors=True)
    result['context'] = machine_context()
    return result


# -- DDS round trip --------------------------------------------------------------------------

class _PingLoop:
    """Ping/pong on one kept wait set; with ``echo`` (a subscription and publisher), the echo
    side is served by the same loop (the one-process baseline)."""

    def __init__(self, context, publisher, pong, echo=None):
        self.publisher, self.pong, self.echo = publisher, pong, echo
        self.subscriptions = [pong] + ([echo[0]] if echo else [])
        self.wait_set = _rclpy.WaitSet(len(self.subscriptions), 0, 0, 0, 0, 0, context.handle)
        self.msg = Header()

    def round_trip(self, seq, timeout):
        """Round-trip time [ns] of ping ``seq``, or None after ``timeout`` [s]."""
        wait_set, pong = self.wait_set, self.pong
        self.msg.stamp.sec = seq
        start = time.perf_counter_ns()
        deadline = start + int(timeout * 1e9)
        self.publisher.publish(self.msg)
        while True:
            wait_set.clear_entities()
            for sub in self.subscriptions:
                wait_set.add_subscription(sub.handle)
            wait_set.wait(max(0, deadline - time.perf_counter_ns()))
            ready = wait_set.get_ready_entities('subscription')
            if self.echo is not None and self.echo[0].handle.pointer in ready:
                sub, echo_publisher = self.echo
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
                while taken is not None:
                    echo_publisher.publish(taken[0])
                    taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if pong.handle.pointer in ready:
                answered = False
                taken = pong.handle.take_message(pong.msg_type, pong.raw)
                while taken is not None:
                    answered = answered or taken[0].stamp.sec == seq
                    taken = pong.handle.take_message(pong.msg_type, pong.raw)
                if answered:
                    return time.perf_counter_ns() - start
            if time.perf_counter_ns() >= deadline:
                return None

    def measure(self, count, warmup, connect_timeout=30.0):
        """Round-trip times [µs] of ``count`` pings after the echo answered and ``warmup``."""
        seq, deadline = 1, time.monotonic() + connect_timeout
        while self.round_trip(seq, 0.2) is None:  # until the echo is matched and answers
            seq += 1
            if time.monotonic() > deadline:
                raise RuntimeError(f'no pong within {connect_timeout:g} s')
        times = []
        for i in range(warmup + count):
            seq += 1
            elapsed = self.round_trip(seq, 5.0)
            if elapsed is None:
                raise RuntimeError(f'ping {i} got no pong within 5 s')
            if i >= warmup:
                times.append(elapsed / 1e3)
        return times


def _round_trips(count, warmup, in_process):
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    nodes, echo_process, log_dir = [], None, None
    try:
        node = rclpy.create_node('bench_ping', context=context)
        nodes.append(node)
        publisher = node.create_publisher(Header, 'ping', qos.LOCKSTEP)
        pong = node.create_subscription(Header, 'pong', lambda msg: None, qos.LOCKSTEP)
        echo = None
        if in_process:
            echo_node = rclpy.create_node('bench_echo', context=context)
            nodes.append(echo_node)
            echo_publisher = echo_node.create_publisher(Header, 'pong', qos.LOCKSTEP)
            echo = (echo_node.create_subscription(Header, 'ping', lambda msg: None,
                                                  qos.LOCKSTEP), echo_publisher)
        else:
            log_dir = tempfile.mkdtemp(prefix='qt-bench-echo-')
            params = os.path.join(log_dir, 'echo.yaml')
            with open(params, 'w', encoding='utf-8') as stream:
                yaml.safe_dump({'echo': {'ros__parameters': {'role': 'echo'}}}, stream)
            env = dict(os.environ, PYTHONUNBUFFERED='1', ROS_LOG_DIR=os.path.join(log_dir, 'ros'))
            echo_process = NodeProcess('echo', *RELAY, [params], log_dir, env)
        loop = _PingLoop(context, publisher, pong, echo)
        try:
            times = loop.measure(count, warmup)
        except RuntimeError as error:
            if echo_process is not None and echo_process.poll() is not None:
                raise RuntimeError(f'{error}; the echo relay exited with status '
                                   f'{echo_process.poll()}:\n{echo_process.tail()}')
            raise
    finally:
        if echo_process is not None:
            echo_process.stop(STOP_TIMEOUT)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    if log_dir is not None:
        shutil.rmtree(log_dir, ignore_errors=True)
    ordered = sorted(times)
    return {
        'median_us': round(statistics.median(ordered), 1),
        'p99_us': round(ordered[max(0, math.ceil(0.99 * len(ordered)) - 1)], 1),
        'min_us': round(ordered[0], 1),
        'max_us': round(ordered[-1], 1),
    }


def bench_dds_round_trip(count=2000, warmup=200):
    """Round trip to an echo relay process, and between two nodes of this process."""
    two = _round_trips(count, warmup, in_process=False)
    one = _round_trips(count, warmup, in_process=True)
    return {
        'unit': 'µs, publish of the ping to take of its pong',
        'message': 'std_msgs/Header, qos.LOCKSTEP (reliable, transient local, keep last 1000)',
        'count': count,
        'warmup': warmup,
        'measuring_side': 'one kept rcl wait set, take_message on the handles (no executor)',
        'two_processes': dict(two, echo='qt_bringup relay, role echo (spin_lean)'),
        'one_process_baseline': dict(one, echo='second node of the same context, served by '
                                               'the same wait set'),
        'two_over_one_process_median': round(two['median_us'] / one['median_us'], 2),
        'context': machine_context(),
    }


# -- pure cores (benchmarks/ of the repository) ---------------------------------------------

def _repository_benchmark(module, function, unit):
    """Run ``function`` of ``benchmarks/<module>.py`` in the repository at $QT_ROOT."""
    root = os.environ.get('QT_ROOT')
    if not root:
        raise RuntimeError('QT_ROOT is not set (run through ./qt bench)')
    path = os.path.join(root, 'benchmarks', f'{module}.py')
    if not os.path.isfile(path):
        raise RuntimeError(f'{path} is missing')
    if os.path.dirname(path) not in sys.path:
        sys.path.insert(0, os.path.dirname(path))  # for their shared baseline module
    spec = importlib.util.spec_from_file_location(f'qt_{module}', path)
    loaded = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(loaded)
    result = getattr(loaded, function)()
    result['unit'] = unit
    result['context'] = machine_context()
    return result


# name -> (benchmarks/<module>.py, its function, the unit of its figures)
REPOSITORY_BENCHMARKS = {
    'physics_steps': ('bench_dynamics', 'bench_physics_steps',
                      'RK4 steps/s (one vehicle at hover)'),
    'camera_render': ('bench_camera', 'bench_camera_render', 'ms per mono8 frame (median)'),
    'allocation': ('bench_allocation', 'bench_allocation',
                   'µs per MotorAllocator.allocate call (median, p99)'),
    'control_laws': ('bench_laws', 'bench_laws', 'µs per law update (median)'),
    'control_laws_advanced': ('bench_laws_advanced', 'bench_laws_advanced',
                              'µs per law update (median)'),
    'observer': ('bench_observer', 'bench_observer',
                 'µs per step of UDE + rotor-fault observer + supervisor (median)'),
    'tracker': ('bench_tracker', 'bench_tracker', 'ms per frame (median)'),
    'mpc': ('bench_mpc', 'bench_mpc', 'µs per replanning step (median, p99)'),
}

BENCHMARKS = {
    'hover_graph_rtf': bench_hover_graph_rtf,
    'realtime_latency': bench_realtime_latency,
    'dds_round_trip': bench_dds_round_trip,
    'peer_circle': bench_peer_circle,
    **{name: functools.partial(_repository_benchmark, *entry)
       for name, entry in REPOSITORY_BENCHMARKS.items()},
}


def run_benchmarks(name=None):
    """Run one benchmark (or all), print one JSON document; 0, or 1 if one failed."""
    if name is not None and name not in BENCHMARKS:
        raise ValueError(f'no benchmark {name!r}; benchmarks: {", ".join(BENCHMARKS)}')
    results, status = {}, 0
    for key in [name] if name else list(BENCHMARKS):
        started = time.monotonic()
        try:
            results[key] = BENCHMARKS[key]()
        except Exception as error:  # noqa: BLE001 - reported in the JSON, not as a traceback
            status = 1
            frame = traceback.extract_tb(error.__traceback__)[-1]
            results[key] = {'error': f'{type(error).__name__}: {error}',
                            'where': f'{frame.filename}:{frame.lineno} in {frame.name}'}
        results[key]['benchmark_wall_s'] = round(time.monotonic() - started, 1)
    print(json.dumps({'benchmarks': results}, indent=2, ensure_ascii=False))
    sys.stdout.flush()
    return status

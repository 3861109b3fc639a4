"""Benchmark of the motor allocation core: microseconds per ``allocate`` call, per mode.

Run as a script (prints JSON):

    PYTHONPATH=src/qt_control:src/qt_common .venv/bin/python benchmarks/bench_allocation.py

The allocator runs at the control rate (500 Hz: 2000 µs per step for the whole graph), so a
call should stay well under 1 ms even at p99. Three wrench sets, every mode called on the same
wrench in turn (interleaved, so that load changes fall on all modes alike):

- ``flight``: a 500 Hz sequence around hover whose roll, pitch and yaw demands saturate the
  motors about half of the time (gust-like), as the node sees it: the QP modes mostly take
  the feasibility shortcut or the warm start from the previous active set;
- ``random``: independent seeded random wrenches, about 96 % outside the feasible set: the
  warm start rarely helps, so this is close to the cost of the piqp path;
- ``solver_only``: the ``random`` set with the shortcut and the warm start switched off, so
  every call is qpsolvers + piqp + the polish of its solution.

``clip`` (the naive baseline) is measured in the same run; each mode's median is also given
as a multiple of clip's, and the JSON carries the machine-speed baseline of the other
benchmarks (a fixed pure-Python float loop).
"""
import collections
import json
import math
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # ./qt bench loads by path
from baseline import baseline_ops_per_s, machine, use_source_tree  # noqa: E402

use_source_tree('qt_control', 'qt_common')
from qt_common.conventions import GRAVITY  # noqa: E402
from qt_common.vehicle import load_vehicle  # noqa: E402
from qt_control.allocation import MODES, MotorAllocator  # noqa: E402

import numpy as np  # noqa: E402 - after the path set-up, like the project's imports

SEED = 3
CONTROL_RATE = 500.0  # [Hz]
WARMUP = 50


def flight_wrenches(params, count):
    """A 500 Hz wrench sequence around hover that saturates the motors about half the time."""
    rng = np.random.default_rng(SEED)
    t = np.arange(count) / CONTROL_RATE
    weight = params.mass * GRAVITY
    max_roll = 2 * params.max_rotor_thrust * params.arm_length / math.sqrt(2)
    max_yaw = 2 * params.max_rotor_thrust * params.torque_to_thrust
    thrust = weight * (1.0 + 0.35 * np.sin(2 * math.pi * 0.7 * t))
    roll = max_roll * (0.55 * np.sin(2 * math.pi * 1.3 * t) + 0.02 * rng.normal(size=count))
    pitch = 0.45 * max_roll * np.sin(2 * math.pi * 0.9 * t + 1.0)
    yaw = 0.6 * max_yaw * np.sin(2 * math.pi * 0.4 * t)
    return np.column_stack((thrust, roll, pitch, yaw))


def random_wrenches(params, count):
    """Independent wrenches of random commands in [-0.6, 1.6]^4 (mostly infeasible)."""
    rng = np.random.default_rng(SEED + 1)
    matrix = MotorAllocator(params).command_matrix
    return rng.uniform(-0.6, 1.6, size=(count, 4)) @ matrix.T


def _time_modes(allocators, wrenches):
    """Per mode: call times [µs] (after WARMUP calls) and the count of each path taken."""
    times = {mode: [] for mode in allocators}
    paths = {mode: collections.Counter() for mode in allocators}
    clock = time.perf_counter_ns
    for k, wrench in enumerate(wrenches):
        wrench = tuple(float(v) for v in wrench)
        for mode, allocator in allocators.items():
            start = clock()
            allocation = allocator.allocate(wrench, mode)
            elapsed = clock() - start
            if k >= WARMUP:
                times[mode].append(elapsed / 1e3)
                paths[mode][allocation.path] += 1
    return times, paths


def _summary(times, paths, clip_median):
    ordered = sorted(times)
    median = statistics.median(ordered)
    return {
        'median_us': round(median, 2),
        'p99_us': round(ordered[max(0, math.ceil(0.99 * len(ordered)) - 1)], 2),
        'max_us': round(ordered[-1], 2),
        'median_over_clip': round(median / clip_median, 2) if clip_median else None,
        'paths': dict(paths),
    }


def bench_allocation(repeats=2000, vehicle='ardrone2'):
    """Median and p99 µs per ``allocate`` call of every mode over ``repeats`` wrenches per set.

    Returns a JSON-serializable dict.
    """
    params = load_vehicle(vehicle)
    sets = {
        'flight': (flight_wrenches(params, repeats + WARMUP), {}),
        'random': (random_wrenches(params, repeats + WARMUP), {}),
        'solver_only': (random_wrenches(params, repeats + WARMUP),
                        {'shortcut': False, 'warm_start': False}),
    }
    result = {'benchmark': 'qt_control.allocation MotorAllocator.allocate', 'vehicle': vehicle,
              'repeats': repeats, 'warmup_calls': WARMUP, 'baseline_mode': 'clip',
              'solver': 'qpsolvers.solve_qp(solver="piqp")'}
    for name, (wrenches, options) in sets.items():
        modes = MODES if not options else ('clip', 'thesis_qp', 'wrench_qp')
        allocators = {mode: MotorAllocator(params, **options) for mode in modes}
        times, paths = _time_modes(allocators, wrenches)
        clip_median = statistics.median(times['clip'])
        feasible = sum(not any(MotorAllocator(params).allocate(w, 'inverse').saturated)
                       for w in wrenches[WARMUP:])
        result[name] = {'feasible_share': round(feasible / repeats, 3)}
        for mode in modes:
            result[name][mode] = _summary(times[mode], paths[mode], clip_median)
    baseline = baseline_ops_per_s(0.25)
    result.update({
        **machine(baseline),
        'clip_median_baseline_ops': result['flight']['clip']['median_us'] * 1e-6 * baseline,
    })
    return result


if __name__ == '__main__':
    print(json.dumps(bench_allocation(), indent=2))

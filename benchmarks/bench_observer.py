"""Benchmark of the chapter 5 observer cores: median microseconds per observer step.

One step is what the observer node runs per control period: ``UdeObserver.update`` (six axes,
(5.11)), ``RotorFaultObserver.update`` ((5.13)-(5.15) and the LoE fit) and
``Supervisor.update``. Run as a script (prints JSON):

    PYTHONPATH=src/qt_observer:src/qt_common .venv/bin/python benchmarks/bench_observer.py

Target: under 100 us per step in total (5 % of a 2 ms, 500 Hz control period). The inputs are
a precomputed hover with small oscillations and a rotor losing 40 % half way, so the fault
path (LoE above the detection threshold, rotor named) is exercised too. The JSON carries a
baseline measured in the same run (a fixed pure-Python float loop), so results from machines
of different speed can be compared through ``baseline_ops_per_step``.
"""
import json
import math
import os
import statistics
import sys
import time
from collections import namedtuple

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # ./qt bench loads by path
from baseline import baseline_ops_per_s, machine, use_source_tree  # noqa: E402

use_source_tree('qt_observer', 'qt_common')
from qt_common.vehicle import effectiveness_matrix, load_vehicle  # noqa: E402
from qt_observer.rotor_faults import RotorFaultObserver  # noqa: E402
from qt_observer.supervisor import Supervisor  # noqa: E402
from qt_observer.ude import UdeObserver, table_5_1, wrench_part  # noqa: E402

TARGET_US_PER_STEP = 100.0
DT = 0.002  # [s] observer step (500 Hz)

_State = namedtuple('_State', 'position velocity')


def _inputs(vehicle, steps):
    """Per step: (velocities, applied axis inputs, rotor commands, state) of a hover in which
    rotor 1 loses 40 % at the half: rotor 1 is commanded 1/0.6 of the hover thrust while the
    measured rates stay small (the wrench it was asked for is not delivered)."""
    hover, mg = vehicle.hover_command, vehicle.mass * 9.80665
    matrix = effectiveness_matrix(vehicle)
    rows = []
    for k in range(steps):
        t = k * DT
        s, c = math.sin(3.0 * t), math.cos(3.0 * t)
        velocities = (0.01 * s, -0.01 * c, 0.005 * s, 0.02 * c, -0.02 * s, 0.001 * c)
        faulty = k >= steps // 2
        c1 = hover / 0.6 if faulty else hover
        commands = (c1, hover, hover, hover)
        u1, tau_x, tau_y, tau_z = (float(x) for x in matrix @ [
            ci * vehicle.max_rotor_thrust for ci in commands])
        applied = (0.001 * s, 0.001 * c, u1 - mg, tau_x, tau_y, tau_z)
        rows.append((velocities, applied, commands, _State((0.0, 0.0, 1.5), velocities[:3])))
    return rows


def bench_observer(repeats=5000, vehicle='ardrone2'):
    """Median [us] per observer step (UDE + fault observer + supervisor) over ``repeats`` steps.

    Returns a JSON-serializable dict with the total and each part.
    """
    params = load_vehicle(vehicle)
    rows = _inputs(params, repeats)
    ude = UdeObserver(table_5_1(params), DT)
    faults = RotorFaultObserver(params, DT)
    supervisor = Supervisor(params)
    clock = time.perf_counter
    parts = {'ude': [], 'rotor_faults': [], 'supervisor': [], 'total': []}
    for k, (velocities, applied, commands, state) in enumerate(rows):
        t0 = clock()
        estimate = ude.update(velocities, applied)
        t1 = clock()
        fault = faults.update(wrench_part(estimate.u_zeta), commands)
        t2 = clock()
        supervisor.update(k * DT, fault, state)
        t3 = clock()
        if k:  # the first step only initializes the filters
            parts['ude'].append(1e6 * (t1 - t0))
            parts['rotor_faults'].append(1e6 * (t2 - t1))
            parts['supervisor'].append(1e6 * (t3 - t2))
            parts['total'].append(1e6 * (t3 - t0))
    if faults.estimate.faulty_rotor != 1:
        raise RuntimeError('the fault path was not exercised: rotor 1 was not named')
    median = statistics.median(parts['total'])
    baseline = baseline_ops_per_s(0.25)
    return {
        'benchmark': 'qt_observer UDE + rotor faults + supervisor step',
        'vehicle': vehicle,
        'dt_s': DT,
        'repeats': repeats,
        'us_per_step_median': round(median, 2),
        'us_per_step_p90': round(sorted(parts['total'])[int(0.9 * len(parts['total']))], 2),
        'us_median_per_part': {name: round(statistics.median(v), 2)
                               for name, v in parts.items() if name != 'total'},
        'target_us_per_step': TARGET_US_PER_STEP,
        'meets_target': median < TARGET_US_PER_STEP,
        **machine(baseline),
        'baseline_ops_per_step': median * 1e-6 * baseline,
    }


if __name__ == '__main__':
    print(json.dumps(bench_observer(), indent=2))

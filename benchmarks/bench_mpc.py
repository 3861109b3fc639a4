"""Benchmark of the MPC replanner's core: time per replanning step, H_p = 10 and H_p = 50,
unconstrained (the QR gain of (4.20) applied to eps) and constrained (the QP with velocity and
acceleration bounds and the geofence (4.40), qpsolvers + piqp).

Run as a script (prints JSON):

    PYTHONPATH=src/qt_planner:src/qt_common .venv/bin/python benchmarks/bench_mpc.py

Each case flies the receding-horizon closed loop of the controlled model (AR.Drone-like gains,
Table 4.1 weights, H_u = 3, dt = 0.1 s) through a sequence of goals in a 5 x 5 x 2.8 m room,
so that the constrained cases have active bounds. Two figures per case, median and p99 in
microseconds: ``solve_us``, the solve alone (what ``Plan.solve_time`` reports), and
``step_us``, the whole ``MpcPlanner.plan`` call (reference, prediction, solve, plan arrays).
Target: a step well under the 100 ms replanning period (10 Hz). The JSON carries a baseline
measured in the same run (a fixed pure-Python float loop), so results from machines of
different speed can be compared through ``step_baseline_ops``.
"""
import json
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # ./qt bench loads by path
from baseline import baseline_ops_per_s, machine, use_source_tree  # noqa: E402

use_source_tree('qt_planner', 'qt_common')
from qt_planner.mpc import MpcParams, MpcPlanner, closed_loop_model  # noqa: E402

import numpy as np  # noqa: E402 - after the path set-up, like the planner

PERIOD_US = 100_000.0  # [us] the replanning period at dt = 0.1 s
FENCE = ((-1.0, -4.0, 0.2), (4.0, 1.0, 3.0))  # [m]
GOALS = [(3.0, -2.0, 2.0), (4.0, 1.0, 3.0), (-1.0, -4.0, 0.5), (1.5, 0.0, 0.5), (0.0, -3.0, 2.5)]
CASES = {
    'hp10_unconstrained': dict(hp=10),
    'hp10_constrained': dict(hp=10, constrained=True),
    'hp50_unconstrained': dict(hp=50),
    'hp50_constrained': dict(hp=50, constrained=True),
}


def _percentile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q / 100.0 * (len(ordered) - 1))))]


def _fly(params, steps_per_goal):
    """(solve times, step times) [s] of the receding-horizon closed loop through GOALS."""
    planner = MpcPlanner(params)
    a, b, _ = closed_loop_model(params.dt, params.gains_xy, params.gains_z,
                                params.gains_attitude)
    x = np.zeros(a.shape[0])
    x[:3] = (1.5, 0.0, 0.5)
    solves, steps, infeasible = [], [], 0
    k = 0
    for goal in GOALS:
        for _ in range(steps_per_goal):
            state = (x[:3], x[3:6], (x[6], x[7], 0.0), (x[8], x[9], 0.0))
            start = time.perf_counter()
            plan = planner.plan(k * params.dt, state, goal)
            steps.append(time.perf_counter() - start)
            solves.append(plan.solve_time)
            infeasible += not plan.feasible
            s = plan.setpoint
            x = a @ x + b @ np.concatenate([s.position, s.velocity])
            k += 1
    return solves, steps, infeasible


def bench_mpc(steps_per_goal=60, repeats=3):
    """Median and p99 time [us] per replanning step for each case of CASES, each flown
    ``repeats`` times through the goals (``steps_per_goal`` steps each; the first flight warms
    up and is not counted). Returns a JSON-serializable dict."""
    bounds = dict(max_velocity=1.5, max_acceleration=2.0, geofence=FENCE)
    result = {'benchmark': 'qt_planner.mpc MpcPlanner.plan', 'dt_s': 0.1, 'hu': 3,
              'steps_per_goal': steps_per_goal, 'goals': len(GOALS), 'repeats': repeats,
              'bounds': {'max_velocity_m_s': 1.5, 'max_acceleration_m_s2': 2.0,
                         'geofence_m': FENCE}}
    baseline = baseline_ops_per_s(0.25)
    meets = True
    for name, case in CASES.items():
        params = MpcParams(**case, **(bounds if case.get('constrained') else {}))
        _fly(params, 5)  # warm-up: imports (qpsolvers), caches
        solves, steps, infeasible = [], [], 0
        for _ in range(repeats):
            s, t, n = _fly(params, steps_per_goal)
            solves += s
            steps += t
            infeasible += n
        step_median = 1e6 * statistics.median(steps)
        step_p99 = 1e6 * _percentile(steps, 99)
        meets = meets and step_p99 < PERIOD_US
        result[name] = {
            'solve_us_median': round(1e6 * statistics.median(solves), 1),
            'solve_us_p99': round(1e6 * _percentile(solves, 99), 1),
            'step_us_median': round(step_median, 1),
            'step_us_p99': round(step_p99, 1),
            'steps': len(steps),
            'infeasible_steps': infeasible,
            'step_baseline_ops': step_median * 1e-6 * baseline,
        }
    result.update({
        'target_step_us': PERIOD_US,
        'meets_target': meets,
        **machine(baseline),
    })
    return result


if __name__ == '__main__':
    print(json.dumps(bench_mpc(), indent=2))

"""Benchmark of the plant's physics core: RK4 steps per second for one vehicle at hover.

Run as a script (prints JSON):

    PYTHONPATH=src/qt_sim:src/qt_common .venv/bin/python benchmarks/bench_dynamics.py

Target: at least 20 000 steps/s (20x real time at the default 1 kHz physics step). The JSON
carries a baseline measured in the same run (a fixed pure-Python float loop), so results from
machines of different speed can be compared through ``steps_per_baseline_op``.
"""
import json
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # ./qt bench loads by path
from baseline import baseline_ops_per_s, machine, use_source_tree  # noqa: E402

use_source_tree('qt_sim', 'qt_common')
from qt_common.vehicle import load_vehicle  # noqa: E402
from qt_sim.dynamics import Quadrotor, commanded_rotor_speeds  # noqa: E402

TARGET_STEPS_PER_S = 20_000
DT = 1e-3  # [s] physics step


def bench_physics_steps(seconds=2.0, repeats=5, vehicle='ardrone2'):
    """Median RK4 steps/s of one hovering vehicle over ``repeats`` runs sharing ``seconds``.

    Returns a JSON-serializable dict.
    """
    params = load_vehicle(vehicle)
    command = (params.hover_command,) * 4
    rates = []
    for _ in range(repeats):
        sim = Quadrotor(params, position=(0.0, 0.0, 10.0))
        sim.set_state(rotor_speeds=commanded_rotor_speeds(params, command))
        steps, start = 0, time.perf_counter()
        budget = seconds / repeats
        while True:
            for _ in range(500):
                sim.step(DT, command)
            steps += 500
            elapsed = time.perf_counter() - start
            if elapsed >= budget:
                break
        rates.append(steps / elapsed)
        if abs(sim.position[2] - 10.0) > 1e-3:
            raise RuntimeError('hover drifted: the benchmark is not measuring hover')
    median = statistics.median(rates)
    baseline = baseline_ops_per_s(min(0.5, seconds / 4))
    return {
        'benchmark': 'qt_sim.dynamics physics steps',
        'vehicle': vehicle,
        'dt_s': DT,
        'repeats': repeats,
        'steps_per_s_median': round(median, 1),
        'steps_per_s_all': [round(r, 1) for r in rates],
        'target_steps_per_s': TARGET_STEPS_PER_S,
        'meets_target': median >= TARGET_STEPS_PER_S,
        'real_time_factor': round(median * DT, 2),
        **machine(baseline),
        'steps_per_baseline_op': median / baseline,
    }


if __name__ == '__main__':
    print(json.dumps(bench_physics_steps(), indent=2))

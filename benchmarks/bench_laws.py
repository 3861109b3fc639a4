"""Benchmark of the control laws: median microseconds per ``update(state, reference)``.

Run as a script (prints JSON):

    PYTHONPATH=src/qt_control:src/qt_common .venv/bin/python benchmarks/bench_laws.py

The controller runs at 500 Hz (2000 µs per step for the whole graph), so a law should cost a
small fraction of that. Every law is called on the same seeded states in turn (interleaved, so
that load changes fall on all laws alike): states near hover with position errors up to 2 m,
velocities up to 1 m/s, tilts up to 20 degrees and rates up to 1 rad/s, references at random
headings (``thrust_direction``, the emergency modes' law, is timed on the same states).
``linear_feedback`` (5.3) is the baseline: each law's median is also given as a
multiple of its median, and the JSON carries the machine-speed baseline of the other benchmarks
(a fixed pure-Python float loop).
"""
import json
import math
import os
import random
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # ./qt bench loads by path
from baseline import baseline_ops_per_s, machine, use_source_tree  # noqa: E402

use_source_tree('qt_control', 'qt_common')
from qt_common.conventions import quaternion_from_euler  # noqa: E402
from qt_common.state import VehicleState  # noqa: E402
from qt_common.vehicle import load_vehicle  # noqa: E402
from qt_control.backstepping import LinearBackstepping, NonlinearBackstepping  # noqa: E402
from qt_control.law import Reference  # noqa: E402
from qt_control.linear_feedback import LinearFeedback  # noqa: E402
from qt_control.nested_saturation import NestedSaturation  # noqa: E402
from qt_control.thrust_direction import ThrustDirectionFeedback  # noqa: E402

SEED = 5
WARMUP = 50
LAW_CLASSES = (LinearFeedback, LinearBackstepping, NonlinearBackstepping, NestedSaturation,
               ThrustDirectionFeedback)
BASELINE = 'linear_feedback'


def sample_inputs(count, seed=SEED):
    """``count`` seeded (state, reference) pairs near hover (see the module docstring)."""
    rng = random.Random(seed)
    pairs = []
    for k in range(count):
        yaw = rng.uniform(-math.pi, math.pi)
        reference = Reference((rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(0.5, 3)),
                              (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), yaw, 0.0)
        position = tuple(r + rng.uniform(-2, 2) for r in reference.position)
        tilt = math.radians(20)
        quaternion = quaternion_from_euler(rng.uniform(-tilt, tilt), rng.uniform(-tilt, tilt),
                                           yaw + rng.uniform(-0.3, 0.3))
        state = VehicleState(k * 2_000_000, position,
                             tuple(rng.uniform(-1, 1) for _ in range(3)), quaternion,
                             tuple(rng.uniform(-1, 1) for _ in range(3)))
        pairs.append((state, reference))
    return pairs


def bench_laws(repeats=5000, vehicle='ardrone2'):
    """Median and 99th-percentile µs per ``update`` of each law over ``repeats`` seeded inputs.

    Returns a JSON-serializable dict.
    """
    params = load_vehicle(vehicle)
    laws = [law_class(params) for law_class in LAW_CLASSES]
    inputs = sample_inputs(repeats + WARMUP)
    times = {law.name: [] for law in laws}
    clock = time.perf_counter
    for k, (state, reference) in enumerate(inputs):
        for law in laws:
            start = clock()
            output = law.update(state, reference)
            elapsed = clock() - start
            if k >= WARMUP:
                times[law.name].append(1e6 * elapsed)
            if not math.isfinite(output.thrust):
                raise RuntimeError(f'{law.name} returned a non-finite thrust')
    per_law = {}
    for name, samples in times.items():
        samples.sort()
        per_law[name] = {
            'median_us': round(statistics.median(samples), 2),
            'p99_us': round(samples[int(0.99 * (len(samples) - 1))], 2),
        }
    reference_median = per_law[BASELINE]['median_us']
    for result in per_law.values():
        result['over_linear_feedback'] = round(result['median_us'] / reference_median, 2)
    baseline = baseline_ops_per_s(0.25)
    return {
        'benchmark': 'qt_control laws update(state, reference)',
        'vehicle': vehicle,
        'repeats': repeats,
        'laws': per_law,
        'baseline_law': BASELINE,
        **machine(baseline),
    }


if __name__ == '__main__':
    print(json.dumps(bench_laws(), indent=2))

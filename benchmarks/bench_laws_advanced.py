"""Benchmark of the advanced control laws: median microseconds per ``update`` call.

Run as a script (prints JSON):

    PYTHONPATH=src/qt_control:src/qt_common:src/qt_sim .venv/bin/python \
        benchmarks/bench_laws_advanced.py

Laws: HSC (qt_control.hyperbolic), quaternion backstepping, finite time (generator and
sliding-mode attitude) and IBVS (with a detected track), plus the linear feedback (5.3) as the
reference point. Each law is called on a sequence of states around a 1 m circle (tilted,
moving, rotating, stamps 2 ms apart), so that no branch is trivially cheap; every call is timed
on its own with ``time.perf_counter_ns`` and the median is reported. The budget of a law at the
500 Hz control rate is 2000 µs per step. The JSON carries a baseline measured in the same run
(a fixed pure-Python float loop), so results from machines of different speed can be compared
through ``baseline_ops_per_update``.
"""
import json
import math
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # ./qt bench loads by path
from baseline import baseline_ops_per_s, machine, use_source_tree  # noqa: E402

use_source_tree('qt_sim', 'qt_control', 'qt_common')
from qt_common.camera import DownwardCamera, ImageTrack  # noqa: E402
from qt_common.conventions import quaternion_from_euler  # noqa: E402
from qt_common.state import VehicleState  # noqa: E402
from qt_common.vehicle import load_vehicle  # noqa: E402
from qt_control.finite_time import FiniteTimeSlidingMode  # noqa: E402
from qt_control.hyperbolic import HyperbolicSaturation  # noqa: E402
from qt_control.ibvs import ImageBasedVisualServoing  # noqa: E402
from qt_control.law import Reference  # noqa: E402
from qt_control.linear_feedback import LinearFeedback  # noqa: E402
from qt_control.quaternion_backstepping import QuaternionBackstepping  # noqa: E402
from qt_sim.camera import CameraModel, R_BODY_OPTICAL  # noqa: E402

CONTROL_PERIOD_NS = 2_000_000  # [ns] 500 Hz
BUDGET_US = 2000.0             # [µs] one control period


def _inputs(count):
    """``count`` (state, reference, track) triples along a 1 m circle at 1 rad/s."""
    items = []
    for k in range(count):
        t = k * CONTROL_PERIOD_NS * 1e-9
        c, s = math.cos(t), math.sin(t)
        state = VehicleState(
            k * CONTROL_PERIOD_NS, (c + 0.05 * s, s - 0.03 * c, 1.2 + 0.01 * s),
            (-s + 0.02, c, 0.01 * c), quaternion_from_euler(0.05 * s, -0.04 * c, t + 1.5),
            (0.1 * c, -0.2 * s, 1.0))
        reference = Reference((c, s, 1.2), (-s, c, 0.0), (-c, -s, 0.0),
                              math.atan2(c, -s), 1.0)
        track = ImageTrack(state.stamp, True, 150.0 + 10.0 * s, 125.0 - 8.0 * c,
                           10.0 * c, 8.0 * s)
        items.append((state, reference, track))
    return items


def _laws(vehicle):
    camera = CameraModel()
    return {
        'hyperbolic': HyperbolicSaturation(vehicle),
        'quaternion_backstepping': QuaternionBackstepping(vehicle),
        'finite_time': FiniteTimeSlidingMode(vehicle),
        'ibvs': ImageBasedVisualServoing(vehicle, DownwardCamera(
            (camera.fx, camera.fy), (camera.cx, camera.cy), R_BODY_OPTICAL,
            camera.offset_body, 0.1)),
        'linear_feedback': LinearFeedback(vehicle),
    }


def _update_times_us(law, inputs):
    """Wall time [µs] of each ``law.update`` over ``inputs`` (the first 50 warm up)."""
    has_track = hasattr(law, 'set_track')
    clock = time.perf_counter_ns
    times = []
    for k, (state, reference, track) in enumerate(inputs):
        if has_track:
            law.set_track(track)
        start = clock()
        output = law.update(state, reference)
        elapsed = clock() - start
        if k >= 50:
            times.append(elapsed / 1e3)
        if not all(math.isfinite(v) for v in (output.thrust, *output.torque)):
            raise RuntimeError(f'{law.name} produced a non-finite output')
    return times


def bench_laws_advanced(repeats=5000, vehicle='ardrone2'):
    """Median µs per ``update`` of each law over ``repeats`` timed calls (after 50 warm-up).

    Returns a JSON-serializable dict.
    """
    params = load_vehicle(vehicle)
    inputs = _inputs(repeats + 50)
    laws = {}
    for name, law in _laws(params).items():
        times = sorted(_update_times_us(law, inputs))
        laws[name] = {
            'median_us': round(statistics.median(times), 2),
            'p90_us': round(times[int(0.9 * (len(times) - 1))], 2),
            'min_us': round(times[0], 2),
            'share_of_500hz_period': round(statistics.median(times) / BUDGET_US, 4),
        }
    baseline = baseline_ops_per_s(0.5)
    return {
        'benchmark': 'qt_control advanced laws, update() wall time',
        'vehicle': vehicle,
        'repeats': repeats,
        'unit': 'µs per update (median of single calls)',
        'laws': laws,
        'median_us': {name: result['median_us'] for name, result in laws.items()},
        'budget_us_at_500hz': BUDGET_US,
        **machine(baseline),
        'baseline_ops_per_update': {name: round(result['median_us'] * baseline / 1e6, 1)
                                    for name, result in laws.items()},
    }


if __name__ == '__main__':
    print(json.dumps(bench_laws_advanced(), indent=2, ensure_ascii=False))

"""Benchmark of the downward camera's renderer: median milliseconds per mono8 frame.

Run as a script (prints JSON):

    PYTHONPATH=src/qt_sim:src/qt_common .venv/bin/python benchmarks/bench_camera.py

Targets: under 5 ms per frame at 320 x 240 (the AR.Drone 2.0 bottom camera) and under 20 ms
at 640 x 480, for a hovering vehicle with the AGV in view and 2 DN of noise. The JSON carries
a baseline measured in the same run (a fixed pure-Python float loop), so results from
machines of different speed can be compared through ``baseline_ops_per_frame``.
"""
import json
import math
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # ./qt bench loads by path
from baseline import baseline_ops_per_s, machine, use_source_tree  # noqa: E402

use_source_tree('qt_sim', 'qt_common')
from qt_common.conventions import quaternion_from_euler  # noqa: E402
from qt_sim.camera import CameraModel, Renderer  # noqa: E402

TARGET_MS = {'320x240': 5.0, '640x480': 20.0}
SEED = 1
AGV_POSE = (1.0, 2.0, 0.3)  # [m, m, rad]


def _frame_times_ms(renderer, repeats):
    """Wall times [ms] of ``repeats`` frames along a slow orbit 1.2 m above the AGV."""
    times = []
    for k in range(repeats + 1):
        a = 2.0 * math.pi * k / max(repeats, 1)
        position = (AGV_POSE[0] + 0.1 * math.cos(a), AGV_POSE[1] + 0.1 * math.sin(a), 1.3)
        quaternion = quaternion_from_euler(0.03 * math.sin(a), -0.03 * math.cos(a), 0.5 * a)
        start = time.perf_counter()
        image = renderer.render(position, quaternion, agv_pose=AGV_POSE, noise_std=2.0)
        elapsed = time.perf_counter() - start
        if k:  # the first frame warms caches and is not counted
            times.append(1e3 * elapsed)
        if image.shape != (renderer.camera.height, renderer.camera.width):
            raise RuntimeError('the renderer returned a frame of the wrong size')
    return times


def bench_camera_render(repeats=30):
    """Median render time [ms] per frame at 320 x 240 and 640 x 480 over ``repeats`` frames.

    Returns a JSON-serializable dict.
    """
    result = {'benchmark': 'qt_sim.camera Renderer.render', 'repeats': repeats,
              'noise_std_dn': 2.0, 'agv_in_view': True}
    baseline = baseline_ops_per_s(0.25)
    meets = True
    for width, height in ((320, 240), (640, 480)):
        key = f'{width}x{height}'
        start = time.perf_counter()
        renderer = Renderer(CameraModel(width, height), SEED)
        setup = time.perf_counter() - start
        times = _frame_times_ms(renderer, repeats)
        median = statistics.median(times)
        meets = meets and median < TARGET_MS[key]
        result[key] = {
            'ms_per_frame_median': round(median, 3),
            'ms_per_frame_min': round(min(times), 3),
            'ms_per_frame_max': round(max(times), 3),
            'target_ms': TARGET_MS[key],
            'meets_target': median < TARGET_MS[key],
            'setup_s': round(setup, 3),
            'baseline_ops_per_frame': median * 1e-3 * baseline,
        }
    result.update({
        'meets_target': meets,
        **machine(baseline),
    })
    return result


if __name__ == '__main__':
    print(json.dumps(bench_camera_render(), indent=2))

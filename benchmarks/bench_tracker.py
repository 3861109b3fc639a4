"""Benchmark of the vision tracker core: median milliseconds per frame of TargetTracker.update.

Run as a script (prints JSON):

    PYTHONPATH=src/qt_vision:src/qt_sim:src/qt_common .venv/bin/python benchmarks/bench_tracker.py

Three kinds of frame, at 320 x 240 (the AR.Drone 2.0 bottom camera, the default) and at
640 x 480, the vehicle hovering 1.5 m over the AGV driving slowly across the view (2 DN noise):

- ``detection``: a frame on which Shi-Tomasi runs (the tracker reset before it): corner
  strength map, goodFeaturesToTrack, cornerSubPix, clustering, the rule, the Kalman start;
- ``tracking``: a frame tracked from the previous one (pyramidal Lucas-Kanade forward and
  backward, clustering, the rule, a Kalman predict and update), no re-detection;
- ``no_target``: the floor alone (the absolute corner floor rejects everything).

Frames are rendered beforehand; only update() is timed. Parameters: the thesis's values at
320 x 240 and the same scaled by 2 (TrackerParams.scaled) at 640 x 480. Nothing is asserted
about speed: the thesis reports 15-20 ms per frame for the optical flow on the AR.Drone's DSP
(section 4.2); frames come at 30 Hz (33 ms). Wall time (``*_ms_median``) and the process's CPU time
(``*_cpu_ms_median``, OpenCV's worker threads included), which other load on the machine
disturbs less; the 1-minute load average is reported beside them. The JSON carries a
baseline measured in the same run (a fixed pure-Python float loop), so results from machines
of different speed can be compared through ``baseline_ops_per_frame``.
"""
import json
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # ./qt bench loads by path
from baseline import baseline_ops_per_s, machine, use_source_tree  # noqa: E402

use_source_tree('qt_vision', 'qt_sim', 'qt_common')
from qt_sim.camera import CameraModel, Renderer  # noqa: E402
from qt_vision.tracker import TargetTracker, TrackerParams  # noqa: E402

SEED = 1
ALTITUDE = 1.5        # [m] the vehicle above the floor (ch4_vision_detect)
FPS = 30.0            # [Hz]
LEVEL = (1.0, 0.0, 0.0, 0.0)


def _agv(k):
    """AGV pose of frame k: 0.2 m/s across the view, turning at 0.3 rad/s."""
    t = k / FPS
    return (0.02, -0.15 + 0.2 * t, 0.3 * t)


def _timed(tracker, image, stamp):
    """((wall ms, process CPU ms), track) of one update()."""
    cpu, start = time.process_time(), time.perf_counter()
    track = tracker.update(image, stamp)
    wall = time.perf_counter() - start
    return (1e3 * wall, 1e3 * (time.process_time() - cpu)), track


def _median(samples, index):
    return round(statistics.median(s[index] for s in samples), 3)


def bench_tracker(repeats=30):
    """Median update() time [ms] per kind of frame at 320 x 240 and 640 x 480.

    Returns a JSON-serializable dict.
    """
    result = {'benchmark': 'qt_vision.tracker TargetTracker.update', 'repeats': repeats,
              'altitude_m': ALTITUDE, 'noise_std_dn': 2.0}
    baseline = baseline_ops_per_s(0.25)
    for width, height in ((320, 240), (640, 480)):
        key = f'{width}x{height}'
        renderer = Renderer(CameraModel(width, height), SEED)
        params = TrackerParams().scaled(width / 320.0)
        position = (0.0, 0.0, ALTITUDE)
        frames = [renderer.render(position, LEVEL, _agv(k), 2.0) for k in range(repeats + 1)]
        floor = [renderer.render((3.0 + 0.05 * k, 1.0, ALTITUDE), LEVEL, None, 2.0)
                 for k in range(repeats + 1)]
        tracker = TargetTracker(params)
        detection, tracking, no_target, detected = [], [], [], []
        for k, image in enumerate(frames):       # detection frames: reset before each
            tracker.reset()
            ms, track = _timed(tracker, image, k / FPS)
            if k and track.redetected:            # the first call warms caches
                detection.append(ms)
                detected.append(track.detected)
        tracker.reset()
        tracker.update(frames[0], 0.0)
        for k, image in enumerate(frames[1:], start=1):   # tracking frames
            ms, track = _timed(tracker, image, k / FPS)
            if not track.redetected:
                tracking.append(ms)
                detected.append(track.detected)
        tracker.reset()
        for k, image in enumerate(floor):
            ms, track = _timed(tracker, image, k / FPS)
            if k:
                no_target.append(ms)
                if track.detected:
                    raise RuntimeError('the floor alone was detected as the target')
        if not (detection and tracking and all(detected)):
            raise RuntimeError('the AGV was not detected and tracked: not measuring tracking')
        result[key] = {
            'detection_ms_median': _median(detection, 0),
            'tracking_ms_median': _median(tracking, 0),
            'no_target_ms_median': _median(no_target, 0),
            'detection_cpu_ms_median': _median(detection, 1),
            'tracking_cpu_ms_median': _median(tracking, 1),
            'no_target_cpu_ms_median': _median(no_target, 1),
            'detection_frames': len(detection),
            'tracking_frames': len(tracking),
            'detection_radius_px': params.detection_radius_px,
            'baseline_ops_per_frame': {
                'detection': round(_median(detection, 0) * 1e-3 * baseline, 1),
                'tracking': round(_median(tracking, 0) * 1e-3 * baseline, 1),
            },
        }
    result.update({
        **machine(baseline),
        'opencv': __import__('cv2').__version__,
        'opencv_threads': __import__('cv2').getNumThreads(),
        'load_average_1min': round(os.getloadavg()[0], 2),
    })
    return result


if __name__ == '__main__':
    print(json.dumps(bench_tracker(), indent=2))

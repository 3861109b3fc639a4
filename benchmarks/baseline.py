"""What every benchmark shares: the machine-speed baseline it measures in its own run, the
machine it ran on, and the source tree for a checkout run without the workspace sourced."""
import importlib.util
import os
import platform
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def use_source_tree(*packages):
    """Put ``src/<package>`` on sys.path for each of ``packages`` that is not importable."""
    missing = [p for p in packages if importlib.util.find_spec(p) is None]
    sys.path[:0] = [os.path.join(ROOT, 'src', p) for p in missing]


def baseline_ops_per_s(seconds):
    """Multiply-adds per second of a plain Python float loop (machine-speed reference)."""
    count, x, start = 0, 0.0, time.perf_counter()
    while True:
        for _ in range(10_000):
            x = x * 0.999999 + 1.0
        count += 10_000
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return count / elapsed


def machine(baseline):
    """The JSON fields that say where a result was measured: ``baseline`` [ops/s], Python, CPU."""
    return {'baseline_float_ops_per_s': round(baseline, 1),
            'python': platform.python_version(),
            'machine': platform.machine()}

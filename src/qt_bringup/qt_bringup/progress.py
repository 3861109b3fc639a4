"""The progress line of a run on a terminal: simulated time, real-time factor, the supervisor's
mode and what the world does (rotor faults, wind), redrawn in place; mode changes and a crash
get a line of their own. Silent when the output is not a terminal (logs, CI, sweeps)."""
import time

from qt_bringup.criteria import mode_name

REDRAW_PERIOD = 0.25  # [s] wall time between redraws


class Progress:
    """Call :meth:`status` with each sim/status and :meth:`supervisor` with each
    supervisor/state; :meth:`close` ends the line."""

    def __init__(self, stream, name, duration):
        self.stream, self.name, self.duration = stream, name, duration
        try:
            self.enabled = stream is not None and stream.isatty()
        except (OSError, ValueError):  # a closed stream
            self.enabled = False
        self.started = None      # wall time of the first running status
        self.last_drawn = 0.0
        self.mode = None
        self.crashed = False
        self.line = ''

    def status(self, msg):
        if not self.enabled or not msg.running and not msg.finished:
            return
        now = time.monotonic()
        simulated = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if self.started is None:
            self.started = (now, simulated)
        if msg.crashed and not self.crashed:
            self.crashed = True
            self._say(f'{simulated:7.2f} s  crash: {msg.crash_reason}')
        if now - self.last_drawn < REDRAW_PERIOD and not msg.finished:
            return
        self.last_drawn = now
        wall = now - self.started[0]
        rtf = f', {(simulated - self.started[1]) / wall:4.2f}x real time' if wall > 0.5 else ''
        faults = ', '.join(f'M{k + 1} LoE {loe:.2f}' for k, loe in
                           enumerate(msg.rotor_loss_of_effectiveness) if loe > 0)
        wind = (msg.wind.x ** 2 + msg.wind.y ** 2 + msg.wind.z ** 2) ** 0.5
        parts = [f'{self.name}: {simulated:6.2f} / {self.duration:.2f} s simulated{rtf}']
        parts += [f'mode {mode_name(self.mode)}'] if self.mode is not None else []
        parts += [faults] if faults else []
        parts += [f'wind {wind:.1f} m/s'] if wind > 0.05 else []
        self._draw(', '.join(parts))

    def supervisor(self, msg):
        if self.enabled and msg.mode != self.mode:
            if self.mode is not None:
                stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                self._say(f'{stamp:7.2f} s  supervisor: {mode_name(msg.mode)} ({msg.reason})')
            self.mode = msg.mode

    def close(self):
        if self.enabled and self.line:
            self._write('\n')
        self.line = ''

    def _draw(self, line):
        self._write('\r' + line + ' ' * max(0, len(self.line) - len(line)))
        self.line = line

    def _say(self, text):
        """A line of its own above the progress line."""
        self._write('\r' + text + ' ' * max(0, len(self.line) - len(text)) + '\n')
        self.line = ''

    def _write(self, text):
        """Write, or fall silent for good if the terminal is gone (the run goes on)."""
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):
            self.enabled = False

"""The summary of a run, read from its bag: outcome, crash, errors, modes, criteria."""
import math

import numpy as np

from qt_bringup import criteria
from qt_bringup.scenario import DEFAULT_PRESET
from qt_bringup.bag_reader import (position_errors, read_for_summary, stamps, state_messages,
                                   tilts_deg)
from qt_common.conventions import stamp_to_ns

# Topics published on a regular grid of control steps (every step, or every p steps) for the
# whole flight in lockstep: a gap or a missing tail means the bag lost messages.
GRID_TOPICS = ('/odom', '/imu', '/sim/ground_truth', '/reference', '/control/nominal',
               '/control/compensation', '/supervisor/state', '/observer/disturbance',
               '/observer/rotor_faults', '/motors/command', '/target/odom', '/camera/image_raw')
# The topics a summary decodes (the others are only counted, and the grid topics' stamps read
# from their headers): decoding costs about 35 µs a message
DECODED_TOPICS = ('/sim/status', '/supervisor/state', '/sim/ground_truth', '/odom',
                  '/reference', '/motors/command')


def _round(value, digits=5):
    return None if value is None or not math.isfinite(value) else round(float(value), digits)


def flight_figures(messages, events=()):
    """Crash, errors and modes of a run, from its decoded messages."""
    statuses = messages.get('/sim/status', [])
    last = statuses[-1] if statuses else None
    figures = {
        'crashed': bool(last.crashed) if last else None,
        'crash_reason': last.crash_reason if last else '',
        'max_impact_speed': _round(last.impact_speed) if last else None,
        'simulated_time': _round(stamp_to_ns(last.header.stamp) / 1e9) if last else None,
        'command_timeouts': int(last.command_timeouts) if last else None,
        'modes_entered': sorted({criteria.mode_name(m.mode)
                                 for m in messages.get('/supervisor/state', [])}),
    }
    # Errors are measured on the true state when the plant published it (noisy odom otherwise).
    odometry = state_messages(messages)
    setpoints = messages.get('/reference', [])
    t, error = position_errors(odometry, setpoints) if odometry and setpoints else ((), ())
    if len(t):  # none: no reference was in force at any state's stamp
        norm = np.linalg.norm(error, axis=1)
        figures['final_time'] = _round(t[-1])
        figures['final_position_error'] = _round(norm[-1])
        figures['final_error_xyz'] = [_round(e) for e in error[-1]]
        figures['position_rmse'] = _round(float(np.sqrt(np.mean(norm ** 2))))
        figures['_errors'] = (t, norm)
        if events:
            figures['disturbance_response'] = disturbance_response(
                odometry, setpoints, min(float(e['t']) for e in events))
    return figures


def disturbance_response(odometry, setpoints, t_event):
    """How far the vehicle strays after the first scheduled event at ``t_event`` [s]."""
    t, error = position_errors(odometry, setpoints)
    before, after = t < t_event, t >= t_event
    if not before.any() or not after.any():
        return None
    quaternions = [m.pose.pose.orientation for m in odometry]
    referenced = np.isin(stamps(odometry), t)  # the samples position_errors kept
    tilt = tilts_deg(odometry)[referenced]
    yaw = np.degrees([math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
                      for q in quaternions])[referenced]
    return {
        'event_time': _round(t_event),
        'max_altitude_loss': _round(float(-error[after, 2].min())),
        'max_horizontal_error': _round(float(np.linalg.norm(error[after, :2], axis=1).max())),
        'max_tilt_deg_before': _round(float(tilt[before].max()), 3),
        'max_tilt_deg_after': _round(float(tilt[after].max()), 3),
        'max_abs_yaw_deg_after': _round(float(np.abs(yaw[after]).max()), 3),
        'final_position_error': _round(float(np.linalg.norm(error[-1]))),
    }


def lockstep_problems(stamps_by_topic, messages, duration):
    """What in a lockstep run's messages breaks "same scenario and seed, same bag".

    A grid topic (GRID_TOPICS; ``stamps_by_topic``: its header stamps [ns] in recorded order)
    with a gap or without its messages up to ``duration`` [s] (the recorder lost them, or a
    node stopped), plant command timeouts (it held the last command on the wall clock) and
    motor commands that are the allocator's safe fallback (its wall-clock watchdog, or bad
    inputs); ``messages`` holds the decoded /sim/status and /motors/command.
    """
    end = round(duration * 1e9)  # t_N: the state after the last command
    problems, incomplete = [], []
    for topic in GRID_TOPICS:
        t = np.asarray(stamps_by_topic.get(topic, ()), dtype=np.int64)
        if len(t) < 2:
            continue
        period = int(np.diff(t).min())
        gaps = int(np.count_nonzero(np.diff(t) != period))
        if gaps or t[-1] + period < end - period // 2:
            incomplete.append(f'{topic} ({len(t)} messages, {gaps} gaps, the last at '
                              f't = {t[-1] / 1e9:.3f} s)')
    if incomplete:
        problems.append(f'incomplete in the bag up to t = {end / 1e9:.3f} s (a publisher '
                        f'stopped or the recorder lost messages): {", ".join(incomplete)}')
    statuses = messages.get('/sim/status', [])
    last = statuses[-1] if statuses else None
    if last is not None and last.command_timeouts:
        problems.append(f'the plant held the last command {last.command_timeouts} times on '
                        f'its wall-clock timeout (lockstep broken)')
    fallbacks = [m for m in messages.get('/motors/command', []) if m.safe_fallback]
    if fallbacks:
        problems.append(f'{len(fallbacks)} motor commands were the allocator\'s safe fallback, '
                        f'the first at t = {stamp_to_ns(fallbacks[0].header.stamp) / 1e9:.3f} '
                        f's: {fallbacks[0].status}')
    return problems


def realtime_figures(stamps_by_topic, control_rate, stale_commands):
    """How a real-time run kept its period, from the recorder's receive times (log times).

    ``stamps_by_topic``: {topic: (header stamps, log times) [ns]} (bag_reader.read_for_summary).
    The chain latency of step k is the receive time of ``motors/command`` stamped t_k minus
    that of ``odom`` stamped t_k; a step answered within the period has its command before the
    next state is due. ``stale_commands`` is the plant's count of steps integrated with a
    command that did not answer the state they started from.
    """
    period_ns = round(1e9 / control_rate)
    empty = (np.zeros(0, dtype=np.int64),) * 2
    odom_stamps, odom_times = stamps_by_topic.get('/odom', empty)
    command_stamps, command_times = stamps_by_topic.get('/motors/command', empty)
    received = dict(zip(command_stamps.tolist(), command_times.tolist()))
    latencies = np.array([received[s] - t for s, t in zip(odom_stamps.tolist(),
                                                          odom_times.tolist()) if s in received])
    steps = len(odom_stamps)
    figures = {'period_ms': _round(period_ns / 1e6), 'steps': steps,
               'steps_answered': int(latencies.size),
               'stale_commands': stale_commands}
    if latencies.size:
        ms = latencies / 1e6
        figures['latency_ms'] = {'median': _round(float(np.median(ms)), 3),
                                 'p99': _round(float(np.percentile(ms, 99)), 3),
                                 'max': _round(float(ms.max()), 3)}
        figures['answered_within_period'] = _round(
            float(np.count_nonzero(latencies <= period_ns)) / steps, 5)
    return figures


def realtime_warnings(figures):
    """What a real-time run's figures say it did not keep up with."""
    latency = figures.get('latency_ms')
    if latency is None:
        return ['no motors/command answered an odom: no chain latency measured']
    if latency['p99'] > figures['period_ms']:
        return [f'chain latency p99 {latency["p99"]:.3f} ms exceeds the period '
                f'{figures["period_ms"]:.3f} ms ({figures["answered_within_period"]:.2%} of '
                f'the steps answered within it, {figures["stale_commands"]} stale commands)']
    return []


def summarize(scenario, bag_dir, problems=(), interrupted=False, wall_time=None,
              lockstep=True, strict_realtime=False, warnings=()):
    """The summary dict of a run whose bag is ``bag_dir`` (None if it never started); a lockstep
    run's problems include :func:`lockstep_problems`; a real-time run has a ``realtime``
    section, and what it did not keep up with under ``warnings`` (problems with
    ``strict_realtime``), after the bring-up's own ``warnings``."""
    summary = {'scenario': scenario['name'], 'description': scenario.get('description', ''),
               'seed': scenario['seed'],
               'preset': scenario.get('preset', DEFAULT_PRESET),
               'duration': scenario['duration'], 'bag': bag_dir,
               'wall_time': _round(wall_time, 2), 'problems': list(problems),
               'warnings': list(warnings)}
    figures = {}
    if bag_dir is not None:
        try:
            messages, stamped, counts = read_for_summary(
                bag_dir, DECODED_TOPICS + criteria.topics(scenario['success']), GRID_TOPICS)
            figures = flight_figures(messages, scenario['events'])
            figures['message_counts'] = counts
            if lockstep and not interrupted:
                summary['problems'] += lockstep_problems(
                    {topic: pair[0] for topic, pair in stamped.items()}, messages,
                    scenario['duration'])
            if not lockstep:
                statuses = messages.get('/sim/status', [])
                stale = int(statuses[-1].stale_commands) if statuses else None
                summary['realtime'] = realtime_figures(stamped, scenario['control_rate'], stale)
                found = realtime_warnings(summary['realtime'])
                summary['problems' if strict_realtime else 'warnings'] += found
        except Exception as error:  # noqa: BLE001 - an unreadable bag is a result to report
            summary['problems'].append(f'the bag could not be read: {error}')
    judged = criteria.evaluate(scenario['success'], messages, figures,
                               scenario['events']) if figures else []
    figures.pop('_errors', None)
    summary.update(figures)
    summary['criteria'] = [{'name': n, 'passed': p, 'detail': d} for n, p, d in judged]
    if interrupted:
        summary['outcome'] = 'interrupted'
    elif summary['problems'] or not all(p for _, p, _ in judged):
        summary['outcome'] = 'failed'
    else:
        summary['outcome'] = 'passed'
    return summary

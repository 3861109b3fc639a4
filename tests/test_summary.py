"""A run's summary says when its bag is not what lockstep promises (lockstep_problems)."""
from types import SimpleNamespace

from qt_common.conventions import ns_to_stamp
from qt_common.lockstep import step_period_ns
from qt_bringup.summary import lockstep_problems as problems_of_stamps

STEP = step_period_ns(250.0)
DURATION = 2.0              # [s]: steps 0..499 carry a state, t_500 = 2 s is the end
STEPS = round(DURATION * 250.0)


def stamped(step, **fields):
    stamp = ns_to_stamp(step * STEP, SimpleNamespace(sec=0, nanosec=0))
    return SimpleNamespace(header=SimpleNamespace(stamp=stamp), **fields)


def command(step, fallback=False, status=''):
    return stamped(step, safe_fallback=fallback, status=status)


def complete_run():
    """Messages of a complete lockstep run: odom and commands every step, target every 5."""
    return {'/odom': [stamped(k) for k in range(STEPS)],
            '/motors/command': [command(k) for k in range(STEPS)],
            '/target/odom': [stamped(k) for k in range(0, STEPS, 5)],
            '/sim/status': [stamped(STEPS, command_timeouts=0)]}


def lockstep_problems(messages, duration):
    """The summary's check on messages given decoded: their header stamps, the rest as is."""
    stamps = {topic: [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                      for m in msgs] for topic, msgs in messages.items()}
    return problems_of_stamps(stamps, messages, duration)


def test_a_complete_run_has_no_problem():
    assert lockstep_problems(complete_run(), DURATION) == []


def test_a_lost_last_message_is_reported_with_its_topic():
    """Given the last odom missing (a publisher that left before the recorder had it), the
    problem names /odom and where it stops."""
    messages = complete_run()
    messages['/odom'].pop()
    problems = lockstep_problems(messages, DURATION)
    assert len(problems) == 1
    assert '/odom (499 messages, 0 gaps, the last at t = 1.992 s)' in problems[0]
    assert '/motors/command' not in problems[0]


def test_a_gap_is_reported():
    messages = complete_run()
    del messages['/target/odom'][10]
    problems = lockstep_problems(messages, DURATION)
    assert len(problems) == 1 and '/target/odom (99 messages, 1 gaps' in problems[0]


def test_plant_timeouts_and_fallback_commands_are_reported():
    """Given two plant command timeouts and one safe-fallback command, both are reported, the
    fallback with its time and reason."""
    messages = complete_run()
    messages['/sim/status'][-1].command_timeouts = 2
    messages['/motors/command'][100] = command(100, True, 'controller silent')
    problems = lockstep_problems(messages, DURATION)
    assert len(problems) == 2
    assert 'held the last command 2 times' in problems[0]
    assert problems[1].startswith('1 motor commands') and 't = 0.400 s' in problems[1]
    assert 'controller silent' in problems[1]


def test_a_run_on_a_terminal_shows_one_progress_line_and_its_mode_changes(tmp_path):
    """Given a short flight through a rotor fault with its output on a terminal (a pty), the
    run redraws one progress line (simulated time, the fault) and gives the supervisor's mode
    change a line of its own; with its output in a pipe (every other test) it prints none."""
    import os
    import pty
    import select
    import subprocess
    import sys
    from conftest import ROOT
    scenario = os.path.join(ROOT, 'bags', 'fixtures', 'loe_short', 'loe_short.yaml')
    leader, follower = pty.openpty()
    environment = dict(os.environ)
    environment.pop('ROS_DOMAIN_ID', None)
    process = subprocess.Popen([sys.executable, '-m', 'qt_bringup.cli', 'run', scenario,
                                '--out', str(tmp_path / 'run')], cwd=ROOT, env=environment,
                               stdout=subprocess.DEVNULL, stderr=follower)
    os.close(follower)
    shown = b''
    while True:
        ready, _, _ = select.select([leader], [], [], 300)
        try:
            chunk = os.read(leader, 65536) if ready else b''
        except OSError:  # the run ended and closed the terminal
            chunk = b''
        if not chunk:
            break
        shown += chunk
    assert process.wait(timeout=60) == 0
    text = shown.decode(errors='replace')
    assert '\rloe_short: ' in text and '1.20 / 1.20 s simulated' in text, text[-2000:]
    assert 'M1 LoE 0.60' in text
    assert 's  supervisor: EMERGENCY (' in text

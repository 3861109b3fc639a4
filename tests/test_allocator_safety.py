"""The allocator's controlled descent when the controller dies in flight (issue #6).

The hover scenario is started in the background; a few seconds (simulated) after take-off the
controller process is SIGKILLed. In lockstep nothing then triggers the allocator: it must notice
the silence on control/nominal while odom waits for its command, and land the vehicle itself.
"""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, kill_node_when, spin_until
from qt_bringup.bag_reader import read_messages, stamps

KILL_AT = 4.0       # [s] simulated: hover at 1 m is reached by then (take-off from rest)
DURATION = 9.0      # [s] simulated: 1 m at 0.5 m/s with the flare takes about 2.6 s
CONTROL_RATE = 500.0


@pytest.mark.alone  # killed once sim/status passes KILL_AT: a starved probe kills late
def test_killing_the_controller_in_flight_lands_the_vehicle(tmp_path, ros_node):
    """Given the hover scenario in flight at 1 m, when the controller process is killed at
    4 s, then the allocator answers every state with a controlled descent flagged
    safe_fallback, the vehicle lands (z < 5 cm) without a crash (impact < 1 m/s), every motor
    command is finite and within [0, 1], and the summary names the dead controller."""
    from qt_common import qos
    from qt_msgs.msg import SimStatus
    node, executor = ros_node
    status = []
    node.create_subscription(SimStatus, 'sim/status', status.append, qos.LATCHED)
    out = tmp_path / 'run'
    env = dict(os.environ, QT_RUN_FLY_ON_DEATH='controller')
    run = subprocess.Popen([sys.executable, '-m', 'qt_bringup.cli', 'run', 'hover', '--out',
                            str(out), '--set', f'plant.duration={DURATION}'],
                           cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True)
    output = kill_node_when(run, str(out / 'params' / 'controller.yaml'), lambda: (
        spin_until(executor, lambda: status and status[-1].step / CONTROL_RATE >= KILL_AT, 0.05)))
    summary = json.loads((out / 'summary.json').read_text())
    assert any('controller died' in p for p in summary['problems']), (summary, output[-3000:])
    assert summary['crashed'] is False, summary
    assert summary['max_impact_speed'] < 1.0, summary

    messages = read_messages(out / 'bag', ['/motors/command', '/control/nominal',
                                           '/sim/ground_truth', '/sim/status'])
    commands = messages['/motors/command']
    t_cmd = stamps(commands)
    values = np.array([m.command for m in commands])
    assert np.all(np.isfinite(values)) and values.min() >= 0.0 and values.max() <= 1.0
    # lockstep: one command per step, every step to the end
    assert len(commands) == round(DURATION * CONTROL_RATE)
    assert np.allclose(np.diff(t_cmd), 1.0 / CONTROL_RATE)
    last_nominal = stamps(messages['/control/nominal'])[-1]
    assert KILL_AT - 0.1 <= last_nominal <= KILL_AT + 1.5  # later when the probe is starved
    fallback = np.array([m.safe_fallback for m in commands])
    # The descent answers every step after the last effort the allocator got, and only those.
    # A process killed while it publishes can deliver its last message to one reader and not
    # to the other (seen with a bare publisher and two subscribers), so the last effort the
    # recorder got may be one step before or after it: the first descent step is 0, 1 or 2
    # steps after the last recorded effort (1 when both got the same).
    first_fallback = np.flatnonzero(fallback)[0]
    assert fallback[first_fallback:].all()
    assert round((t_cmd[first_fallback] - last_nominal) * CONTROL_RATE) in (0, 1, 2)
    assert 'controlled descent' in commands[-1].status
    assert values[-1].max() == 0.0  # landed: motors stopped

    truth = messages['/sim/ground_truth']
    t = stamps(truth)
    z = np.array([m.pose.pose.position.z for m in truth])
    assert z[t <= last_nominal][-1] > 0.9  # it was flying when the controller died
    assert z[-1] < 0.05
    landed = t[np.flatnonzero(z > 0.01)[-1]]
    last_status = messages['/sim/status'][-1]
    assert last_status.on_ground and not last_status.crashed
    print(f'controller killed at {last_nominal:.3f} s, touchdown at {landed:.3f} s '
          f'({landed - last_nominal:.2f} s), impact {summary["max_impact_speed"]:.3f} m/s, '
          f'final z {z[-1]:.4f} m, plant command timeouts {last_status.command_timeouts}, '
          f'wall {summary["wall_time"]} s')
    assert math.isfinite(landed)


def test_allocator_alone_descends_on_silence_and_resumes_with_the_controller(ros_node,
                                                                            start_node):
    """Given an allocator node fed odom and control/nominal by hand: a state without its
    effort is answered after controller_timeout with a descent command (same stamp, flagged,
    below the hover command since it sinks); further states are answered at once, also a state
    with a NaN velocity (finite commands); an effort arriving again is allocated normally and
    its state not answered twice; a new silence on the ground stops the motors."""
    from qt_common import qos
    from qt_common.conventions import quaternion_from_euler
    from qt_common.state import VehicleState, fill_odometry
    from qt_common.vehicle import load_vehicle
    from nav_msgs.msg import Odometry
    from qt_msgs.msg import ControlEffort, MotorCommand
    node, executor = ros_node
    hover = load_vehicle('ardrone2')
    step = 2_000_000  # [ns] at 500 Hz
    commands = []
    node.create_subscription(MotorCommand, 'motors/command', commands.append, qos.LOCKSTEP)
    odom_pub = node.create_publisher(Odometry, 'odom', qos.LOCKSTEP)
    effort_pub = node.create_publisher(ControlEffort, 'control/nominal', qos.LIVELY)
    start_node('qt_control', 'allocator', '-p', 'controller_timeout:=0.3')
    assert spin_until(executor, lambda: odom_pub.get_subscription_count()
                      and effort_pub.get_subscription_count())

    def odom(k, z=1.0, velocity=(0.0, 0.0, 0.0)):
        state = VehicleState(k * step, (0.0, 0.0, z), velocity,
                             quaternion_from_euler(0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        odom_pub.publish(fill_odometry(Odometry(), state))

    def effort(k):
        msg = ControlEffort(thrust=hover.mass * 9.81, valid=True)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * step, 1_000_000_000)
        effort_pub.publish(msg)

    def answered(k):
        return [c for c in commands
                if c.header.stamp.sec * 1_000_000_000 + c.header.stamp.nanosec == k * step]

    odom(0)
    effort(0)
    assert spin_until(executor, lambda: answered(0), 5.0)
    assert not answered(0)[0].safe_fallback
    odom(1)  # the controller is silent from here
    assert spin_until(executor, lambda: answered(1), 5.0)
    first = answered(1)[0]
    assert first.safe_fallback and 'controller silent' in first.status
    assert all(0.0 <= c < hover.hover_command for c in first.command), first.command
    odom(2, velocity=(0.0, float('nan'), 0.0))
    assert spin_until(executor, lambda: answered(2), 2.0)
    assert answered(2)[0].safe_fallback
    assert all(math.isfinite(c) and 0.0 <= c <= 1.0 for c in answered(2)[0].command)
    effort(3)  # the controller is back
    assert spin_until(executor, lambda: answered(3), 5.0)
    assert not answered(3)[0].safe_fallback
    odom(3)
    odom(4, z=0.0)  # on the ground, silent again
    assert spin_until(executor, lambda: answered(4), 5.0)
    assert len(answered(3)) == 1
    landed = answered(4)[0]
    assert landed.safe_fallback and list(landed.command) == [0.0] * 4, landed
    assert all(math.isfinite(c) and 0.0 <= c <= 1.0 for m in commands for c in m.command)

"""The replanner node as users meet it: the installed executable, fed odom step by step."""
import math

import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path

from conftest import spin_until
from qt_common import qos
from qt_msgs.msg import TrajectorySetpoint

STEP_NS = 2_000_000  # 500 Hz
GOAL = (2.0, 1.0, 1.5)


def odometry(step, position=(0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0)):
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(step * STEP_NS, 1_000_000_000)
    msg.header.frame_id = 'map'
    p = msg.pose.pose.position
    p.x, p.y, p.z = position
    msg.pose.pose.orientation.w = 1.0
    v = msg.twist.twist.linear  # level: body frame = map
    v.x, v.y, v.z = velocity
    return msg


def goal(x, y, z):
    msg = PoseStamped()
    msg.header.frame_id = 'map'
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, y, z
    msg.pose.orientation.w = 1.0
    return msg


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def distance(setpoint, point):
    p = setpoint.position
    return math.dist((p.x, p.y, p.z), point)


class Probe:
    """Publishes odom and goals to the replanner, collects its references and plans.

    The odom is that of a point mass following the references with the controller's PD law
    (kp 2.25, kd 2.4 per axis), so that the plans see the vehicle move.
    """

    def __init__(self, node, executor):
        self.executor = executor
        self.position, self.velocity = [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]
        self.references, self.plans = [], []
        node.create_subscription(TrajectorySetpoint, 'reference', self.references.append,
                                 qos.LOCKSTEP)
        node.create_subscription(Path, 'plan', self.plans.append, qos.LATCHED)
        self.odom_pub = node.create_publisher(Odometry, 'odom', qos.LOCKSTEP)
        self.goal_pub = node.create_publisher(PoseStamped, 'goal', qos.LATCHED)

    def connected(self):
        return spin_until(self.executor, lambda: self.odom_pub.get_subscription_count()
                          and self.goal_pub.get_subscription_count()
                          and self.references is not None)

    def steps(self, steps):
        """Publish odom at ``steps``, one step at a time, each after the reference answering
        the one before; return the references (in order)."""
        start = len(self.references)
        for count, k in enumerate(steps, 1):
            self.odom_pub.publish(odometry(k, self.position, self.velocity))
            assert spin_until(self.executor, lambda: len(self.references) - start >= count), \
                f'no reference for the odom of step {k}'
            reference = self.references[-1]
            r = (reference.position.x, reference.position.y, reference.position.z)
            rv = (reference.velocity.x, reference.velocity.y, reference.velocity.z)
            dt = STEP_NS / 1e9
            for i in range(3):
                a = 2.25 * (r[i] - self.position[i]) + 2.4 * (rv[i] - self.velocity[i])
                self.position[i] += dt * self.velocity[i]
                self.velocity[i] += dt * a
        return self.references[start:]

    def send_goal(self, *point):
        self.goal_pub.publish(goal(*point))
        spin_until(self.executor, lambda: False, timeout=1.0)  # let it arrive


def test_reference_answers_every_step_toward_the_goal_and_plan_is_published(ros_node,
                                                                            start_node):
    """Given the replanner with an initial goal, when odom comes at steps 0 .. 120, then it
    answers each with a reference of the same stamp, that moves toward the goal, and it
    publishes a plan (10 predicted positions in map) at each replan (steps 0, 50, 100)."""
    node, executor = ros_node
    probe = Probe(node, executor)
    process = start_node('qt_planner', 'replanner', '-p', f'initial_goal:={list(GOAL)}')
    assert probe.connected(), 'replanner never subscribed'
    steps = list(range(121))
    references = probe.steps(steps)
    assert [stamp_ns(r) for r in references] == [k * STEP_NS for k in steps]
    assert all(r.header.frame_id == 'map' for r in references)
    start = math.dist((0.0, 0.0, 1.0), GOAL)
    assert distance(references[0], GOAL) < start
    assert math.dist(probe.position, GOAL) < start - 0.1  # the follower got nearer
    # between replans the references are interpolated: they change at every step
    assert references[10].position.x != references[11].position.x
    assert references[0].velocity.x > 0 and references[0].velocity.z > 0  # the line's velocity
    assert spin_until(executor, lambda: len(probe.plans) == 3), f'{len(probe.plans)} plans'
    plan = probe.plans[0]
    assert plan.header.frame_id == 'map' and stamp_ns(plan) == 0 and len(plan.poses) == 10
    assert stamp_ns(plan.poses[0]) == 100_000_000  # the MPC's dt after the replan
    assert [stamp_ns(p) for p in probe.plans] == [0, 50 * STEP_NS, 100 * STEP_NS]
    assert process.poll() is None


def test_a_new_goal_is_followed_and_a_nan_goal_refused(ros_node, start_node):
    """Given the replanner on its way, a new goal is taken at the next replan; a NaN goal
    after it is refused with an error log, the references keep heading to the previous
    goal, and the node keeps running."""
    node, executor = ros_node
    probe = Probe(node, executor)
    process = start_node('qt_planner', 'replanner', '-p', f'initial_goal:={list(GOAL)}')
    assert probe.connected()
    first = probe.steps(range(0, 10))
    assert first[-1].position.x > 0  # toward (2, 1, 1.5)
    probe.send_goal(-2.0, 0.0, 1.0)
    references = probe.steps(range(10, 151))
    assert references[-1].position.x < 0 < references[0].position.x  # taken at step 50
    probe.send_goal(math.nan, 0.0, 1.0)
    before = math.dist(probe.position, (-2.0, 0.0, 1.0))
    later = probe.steps(range(151, 401))
    assert all(math.isfinite(r.position.x) for r in later)
    assert math.dist(probe.position, (-2.0, 0.0, 1.0)) < before - 0.1
    assert later[-1].position.x < 0
    assert process.poll() is None
    process.terminate()
    output, _ = process.communicate(timeout=10)
    assert 'goal refused' in output and 'finite' in output, output


@pytest.mark.parametrize('parameter, value, accepted', [
    ('replan_period_steps', '0', '[1, 10000] steps'),
    ('preset', 'fast', "'table_4_1'"),
    ('initial_goal', '[100.0, 0.0, 1.0]', 'geofence'),
    ('geofence', '[1.0, 2.0]', '6 values'),
])
def test_bad_parameter_exits_at_once_naming_it(start_node, parameter, value, accepted):
    process = start_node('qt_planner', 'replanner', '-p', f'{parameter}:={value}')
    output, _ = process.communicate(timeout=20)
    assert process.returncode == 2, output
    assert f"'{parameter}'" in output and accepted in output, output


def test_constrained_variant_answers_toward_the_goal(ros_node, start_node):
    """constrained with an acceleration bound (and the default geofence) solves the QP at
    each replan and still answers every step, toward the goal (slower: the bound)."""
    node, executor = ros_node
    probe = Probe(node, executor)
    start_node('qt_planner', 'replanner', '-p', 'constrained:=true', '-p', 'max_acceleration:=2.0',
               '-p', f'initial_goal:={list(GOAL)}')
    assert probe.connected()
    references = probe.steps(range(0, 121))
    assert distance(references[0], GOAL) < math.dist((0.0, 0.0, 1.0), GOAL)
    assert math.dist(probe.position, GOAL) < math.dist((0.0, 0.0, 1.0), GOAL) - 0.05


HELIX = ('{kind: vertical_helix, center: [0.0, 0.0], radius: 1.0, omega: 0.5, '
         'heights: [[0.0, 1.0], [10.0, 2.0]], start: 1.2}')


def test_path_is_held_before_its_start_then_followed(ros_node, start_node):
    """Given ``path`` (a vertical helix starting at 1.2 s from (1, 0, 1)) and the follower at
    (0, 0, 1), the references first head for the path's first point (hold), then, once the
    path runs, move on along the circle (y grows, toward the path's point at 0.5 m/s); a goal
    arriving meanwhile is refused (the path wins)."""
    node, executor = ros_node
    probe = Probe(node, executor)
    process = start_node('qt_planner', 'replanner', '-p', f"path:='{HELIX}'")  # YAML text
    assert probe.connected()
    early = probe.steps(range(0, 100))  # plans at 0 and 0.1 s see the hold alone (to 1.1 s)
    assert early[0].position.x > 0  # toward (1, 0, 1)
    assert all(r.position.y == 0.0 and r.position.z == pytest.approx(1.0) for r in early)
    probe.send_goal(-2.0, 0.0, 1.0)
    later = probe.steps(range(100, 1801))  # to 3.6 s
    x, y = later[-1].position.x, later[-1].position.y
    angle = math.atan2(y, x)  # the path's angle at 3.6 s is 0.5 (3.6 - 1.2) = 1.2 rad
    assert 0.8 < angle < 1.5 and later[-1].position.z > 1.1, (x, y, later[-1].position.z)
    assert math.dist(probe.position[:2], (math.cos(1.2), math.sin(1.2))) < 0.3
    assert process.poll() is None
    process.terminate()
    output, _ = process.communicate(timeout=10)
    assert 'following the path' in output and 'refused' in output, output


@pytest.mark.parametrize('value, accepted', [
    ('{kind: spiral}', 'kind'),
    ('{kind: circle, center: [30.0, 0.0, 1.0], radius: 1.0, omega: 1.0}', 'geofence'),
])
def test_bad_path_exits_at_once_naming_it(start_node, value, accepted):
    process = start_node('qt_planner', 'replanner', '-p', f"path:='{value}'")
    output, _ = process.communicate(timeout=20)
    assert process.returncode == 2, output
    assert "'path'" in output and accepted in output, output

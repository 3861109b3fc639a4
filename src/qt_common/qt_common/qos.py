"""The QoS table of the stack: every publisher and subscription takes its profile from here.

| profile   | reliability | durability      | history, depth | used for                               |
|-----------|-------------|-----------------|----------------|----------------------------------------|
| LOCKSTEP  | reliable    | transient local | keep last 1000 | odom, imu, motors/command, reference,  |
|           |             |                 |                | observer/*, target/*                   |
| LIVELY    | as LOCKSTEP, plus automatic liveliness, lease 0.5 s | control/nominal,        |
|           |             |                 |                | control/compensation, supervisor/state |
| LATCHED   | reliable    | transient local | keep last 100  | sim/events, sim/status, plan           |
| SENSOR    | best effort | volatile        | keep last 5    | camera and IMU in real-time mode       |
| CLOCK     | best effort | volatile        | keep last 1    | /clock (what rclpy's TimeSource uses)  |

Lockstep topics are transient local so that a subscriber whose DDS match completes a moment
after the graph reported it still receives step 0, and deep so that a slow recorder does not
lose a message while the chain runs ahead of it (the chain waits for nobody but itself).

LIVELY lets the allocator tell a dead controller from a slow one, and the controller and the
allocator a dead observer from a slow one: the middleware's own threads assert the
publisher's liveliness, so a process that is killed is reported lost within the lease (about
0.4 s), while one that is only slow (a loaded machine) is not.
A publisher of ``control/nominal`` must offer a lease of at most LIVENESS_LEASE (this profile)
to match the allocator's subscription.
"""
from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

LIVENESS_LEASE = 0.5  # [s]

LOCKSTEP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
LIVELY = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL,
                    liveliness=LivelinessPolicy.AUTOMATIC,
                    liveliness_lease_duration=Duration(seconds=LIVENESS_LEASE))
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
SENSOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                    reliability=ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.VOLATILE)
CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                   reliability=ReliabilityPolicy.BEST_EFFORT,
                   durability=DurabilityPolicy.VOLATILE)

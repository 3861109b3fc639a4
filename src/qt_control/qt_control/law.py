"""The interface every control law implements, and the plain data it exchanges.

A law is a class with no ROS import: built from the vehicle and its gains, it maps
``update(state, reference)`` to a :class:`ControlOutput`. ``start(state, desired)`` is called
before the first update of a law that takes over a flight at ``state`` (a VehicleState) from
another law whose last desired attitude was ``desired`` (w, x, y, z): what the law keeps between
updates starts from them (q_d continues ``desired``'s hemisphere; a trajectory generator starts
at the vehicle's position and velocity), so that a switch brings no bump of the law's own
making; a memoryless law has nothing to set. The controller node picks a law by name from
:data:`qt_control.laws.LAWS` and decides what to do when an output is not valid.
"""
from collections import namedtuple

Reference = namedtuple('Reference', [
    'position',      # [m] (x, y, z) in map
    'velocity',      # [m/s]
    'acceleration',  # [m/s^2]
    'yaw',           # [rad]
    'yaw_rate',      # [rad/s]
    'jerk',          # [m/s^3] (0, 0, 0) unless the reference carries it
], defaults=((0.0, 0.0, 0.0),))

ControlOutput = namedtuple('ControlOutput', [
    'thrust',              # [N] u1 along body z
    'torque',              # [N m] (tau_x, tau_y, tau_z) in base_link
    'desired_quaternion',  # (w, x, y, z) the attitude the law asked for
])


def hover_reference(position, yaw=0.0):
    """A reference that holds ``position`` [m] at heading ``yaw`` [rad]."""
    return Reference(tuple(position), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), yaw, 0.0)


Override = namedtuple('Override', [
    'position',       # [m] (x, y, z) set-point in map
    'velocity',       # [m/s] feed-forward
    'yaw_rate_mode',  # True: yaw is given up, only its rate is controlled
    'yaw_rate',       # [rad/s] psi_dot_d
    'motors_off',     # True: on the ground, stop the motors
])


def supervised_reference(override, measured_yaw, nominal_yaw):
    """The reference the supervisor's ``override`` asks for.

    Reconfiguration of section 5.3 (emergency mode E_M): the position set-point and velocity
    feed-forward replace the nominal reference; in yaw-rate mode the heading reference is the
    measured heading ``measured_yaw`` (no heading error), so that a law's yaw loop acts on the
    rate error r - psi_dot_d alone; otherwise the nominal heading ``nominal_yaw`` stays [rad].
    """
    heading = measured_yaw if override.yaw_rate_mode else nominal_yaw
    return Reference(tuple(override.position), tuple(override.velocity), (0.0, 0.0, 0.0),
                     heading, override.yaw_rate)

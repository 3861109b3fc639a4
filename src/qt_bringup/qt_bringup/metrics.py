"""Performance indices of a run, as the thesis tabulates them (Tables 3.2-3.3, 5.2-5.3).

The index functions are pure (numpy only). Each takes sample times ``t`` [s] (increasing, N) and
errors ``e`` (N, or N x k: one column per axis) and returns a float (or one per column).

Conventions, used by every integral index:

* **Window.** The integrals run over the samples given, from the first sample ``t[0]`` to the
  last ``t[-1]``; the window length is ``T = t[-1] - t[0]``. The time weight of ITAE / ITSE is
  the time since the start of the window, ``tau = t - t[0]`` (not the absolute stamp), so an
  index of a window cut with ``after`` does not depend on when the window starts.
* **Integration.** Trapezoidal rule over the (possibly non-uniform) sample times:
  ``int f dt ~ sum_k (f_k + f_{k+1}) / 2 * (t_{k+1} - t_k)``. It is exact for integrands linear
  in time, so a constant error ``e`` over ``T`` gives exactly IAE = |e| T, ISE = e^2 T,
  ITAE = |e| T^2 / 2, ITSE = e^2 T^2 / 2.
* **RMSE** is the root of the sample mean of e^2 (not time-weighted), as Table 5.2.
* **Total variation** (Table 5.3) is ``TV = sum_k |u_{k+1} - u_k|`` over consecutive samples of
  one control input; it does not depend on time.

``run_metrics`` reads a run's bag and computes all of them (the bag reading is imported lazily,
so this module itself needs only numpy).
"""
import math

import numpy as np

AXES = ('x', 'y', 'z', 'yaw')
INDICES = ('iae', 'ise', 'itae', 'itse', 'rmse')
INPUTS = ('thrust', 'torque_x', 'torque_y', 'torque_z')


def _prepare(t, e):
    t = np.asarray(t, dtype=float).reshape(-1)
    e = np.asarray(e, dtype=float)
    if e.shape[0] != t.shape[0]:
        raise ValueError(f'{t.shape[0]} times but {e.shape[0]} error samples')
    if t.size > 1 and np.any(np.diff(t) < 0):
        raise ValueError('sample times must not decrease')
    return t, e


def _integral(t, f):
    """Trapezoidal integral of f (N or N x k) over t, along the first axis."""
    if t.size < 2:
        return np.zeros(f.shape[1:]) if f.ndim > 1 else 0.0
    dt = np.diff(t).reshape((-1,) + (1,) * (f.ndim - 1))
    return np.sum((f[1:] + f[:-1]) * 0.5 * dt, axis=0)


def _out(value):
    return float(value) if np.ndim(value) == 0 else np.asarray(value, dtype=float)


def iae(t, e):
    """Integral of the absolute error, IAE = int_0^T |e(tau)| dtau (trapezoidal)."""
    t, e = _prepare(t, e)
    return _out(_integral(t, np.abs(e)))


def ise(t, e):
    """Integral of the squared error, ISE = int_0^T e(tau)^2 dtau (trapezoidal)."""
    t, e = _prepare(t, e)
    return _out(_integral(t, e ** 2))


def _tau(t, e):
    tau = t - t[0] if t.size else t
    return tau.reshape((-1,) + (1,) * (e.ndim - 1))


def itae(t, e):
    """Time-weighted absolute error, ITAE = int_0^T tau |e(tau)| dtau, tau = t - t[0]."""
    t, e = _prepare(t, e)
    return _out(_integral(t, _tau(t, e) * np.abs(e)))


def itse(t, e):
    """Time-weighted squared error, ITSE = int_0^T tau e(tau)^2 dtau, tau = t - t[0]."""
    t, e = _prepare(t, e)
    return _out(_integral(t, _tau(t, e) * e ** 2))


def rmse(e):
    """Root mean square error sqrt(mean_k e_k^2) over the samples (per column); NaN if empty."""
    e = np.asarray(e, dtype=float)
    if e.shape[0] == 0:
        return _out(np.full(e.shape[1:], math.nan)) if e.ndim > 1 else math.nan
    return _out(np.sqrt(np.mean(e ** 2, axis=0)))


def total_variation(u):
    """TV = sum_k |u_{k+1} - u_k| of each control input (per column of u: N or N x m)."""
    u = np.asarray(u, dtype=float)
    if u.shape[0] < 2:
        return _out(np.zeros(u.shape[1:])) if u.ndim > 1 else 0.0
    return _out(np.sum(np.abs(np.diff(u, axis=0)), axis=0))


def indices(t, e):
    """{'iae', 'ise', 'itae', 'itse', 'rmse'} of one error signal (1-D)."""
    return {'iae': iae(t, e), 'ise': ise(t, e), 'itae': itae(t, e), 'itse': itse(t, e),
            'rmse': rmse(e), 'samples': int(np.size(e))}


def wrap_angle(a):
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(a, dtype=float) + math.pi) % (2 * math.pi) - math.pi


def euler_from_quaternions(q):
    """ZYX (roll, pitch, yaw) [rad], N x 3, of (w, x, y, z) quaternions N x 4 (as (3.100))."""
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=1)


def in_force(t_samples, t_ref):
    """Index of the reference sample in force at each of ``t_samples`` (-1: none yet)."""
    return np.searchsorted(np.asarray(t_ref, dtype=float),
                           np.asarray(t_samples, dtype=float) + 1e-12, side='right') - 1


# --- from a bag ------------------------------------------------------------------------------

def _efforts(messages):
    """(stamps [s], N x 4 [thrust, torque x, y, z]) of qt_msgs/ControlEffort messages."""
    from qt_bringup.bag_reader import stamps
    return stamps(messages), np.array(
        [[m.thrust, m.torque.x, m.torque.y, m.torque.z] for m in messages],
        dtype=float).reshape(-1, 4)


def tracking_signals(messages):
    """Aligned state and reference of a run, from its decoded messages (None if missing).

    Returns {'topic', 't', 'position' N x 3, 'attitude' N x 3 (roll, pitch, yaw), 'reference'
    N x 3, 'reference_yaw' N, 'error' N x 4 (x, y, z, wrapped yaw)}: each state sample of
    /sim/ground_truth (or /odom) against the /reference sample in force at its stamp.
    """
    from qt_bringup.bag_reader import odometry_positions, setpoint_positions
    topic = '/sim/ground_truth' if messages.get('/sim/ground_truth') else '/odom'
    odometry, setpoints = messages.get(topic, []), messages.get('/reference', [])
    if not odometry or not setpoints:
        return None
    t, position = odometry_positions(odometry)
    quaternions = np.array([[m.pose.pose.orientation.w, m.pose.pose.orientation.x,
                             m.pose.pose.orientation.y, m.pose.pose.orientation.z]
                            for m in odometry])
    attitude = euler_from_quaternions(quaternions)
    t_ref, reference = setpoint_positions(setpoints)
    reference_yaw = np.array([m.yaw for m in setpoints], dtype=float)
    index = in_force(t, t_ref)
    keep = index >= 0
    index = index[keep]
    error = np.column_stack([position[keep] - reference[index],
                             wrap_angle(attitude[keep, 2] - reference_yaw[index])])
    return {'topic': topic, 't': t[keep], 'position': position[keep],
            'attitude': attitude[keep], 'quaternion': quaternions[keep],
            'reference': reference[index], 'reference_yaw': reference_yaw[index],
            'error': error}


def control_signals(messages):
    """{'nominal': (t, U), 'compensation': (t, U), 'total': (t, U)} of the recorded efforts.

    U is N x 4 (thrust, torque x, y, z). 'total' is nominal + the compensation in force at
    each nominal stamp (zero before the first one); only present when compensation is recorded.
    """
    result = {}
    nominal = messages.get('/control/nominal', [])
    compensation = messages.get('/control/compensation', [])
    if nominal:
        result['nominal'] = _efforts(nominal)
    if compensation:
        result['compensation'] = _efforts(compensation)
    if nominal and compensation:
        t_n, u_n = result['nominal']
        t_c, u_c = result['compensation']
        index = in_force(t_n, t_c)
        added = np.where((index >= 0)[:, None], u_c[np.maximum(index, 0)], 0.0)
        result['total'] = (t_n, u_n + added)
    return result


def metrics_from_messages(messages, after=0.0):
    """The indices of decoded messages ({topic: [msg]}); see ``run_metrics``."""
    result = {'after': float(after), 'state_topic': None, 'window': None, 'axes': {}, 'tv': {}}
    tracking = tracking_signals(messages)
    if tracking is not None:
        result['state_topic'] = tracking['topic']
        window = tracking['t'] >= after
        t, error = tracking['t'][window], tracking['error'][window]
        if t.size:
            result['window'] = [float(t[0]), float(t[-1])]
        for column, axis in enumerate(AXES):
            finite = np.isfinite(error[:, column])  # NaN reference yaw: yaw not controlled
            result['axes'][axis] = indices(t[finite], error[finite, column])
    for name, (t, u) in control_signals(messages).items():
        tv = total_variation(u[t >= after])
        result['tv'][name] = {key: float(v) for key, v in zip(INPUTS, np.atleast_1d(tv))}
    return result


def run_metrics(bag_dir, after=0.0):
    """IAE, ISE, ITAE, ITSE, RMSE per axis and TV per control input of the run in ``bag_dir``.

    Errors are state minus reference: /sim/ground_truth (or /odom when the true state was not
    recorded) against the /reference set-point in force at each state stamp, per axis x, y, z
    [m] and yaw [rad] (wrapped to [-pi, pi); samples whose reference yaw is NaN are left out).
    Only samples stamped at or after ``after`` [s] (simulated time) count; the time weight of
    ITAE / ITSE starts at the first such sample. TV is of thrust [N] and each torque [N m] of
    /control/nominal, of /control/compensation when recorded, and of their sum ('total').

    Returns {'after', 'state_topic', 'window': [t0, t1] or None,
    'axes': {axis: {'iae', 'ise', 'itae', 'itse', 'rmse', 'samples'}},
    'tv': {'nominal' | 'compensation' | 'total': {'thrust', 'torque_x', 'torque_y',
    'torque_z'}}}.
    """
    from qt_bringup.bag_reader import read_messages
    topics = ['/sim/ground_truth', '/odom', '/reference', '/control/nominal',
              '/control/compensation']
    return metrics_from_messages(read_messages(bag_dir, topics), after)

"""Unit tests of the MPC replanner qt_planner.mpc (no ROS needed): the prediction matrices of
(4.3) as corrected in ERRATA, the QR least-squares solution (4.18)/(4.20) against the normal
equations (4.10), the constrained variant (velocity, acceleration, geofence (4.40)), the
receding-horizon closed loop of the model toward a step goal and a moving target, and the
rejection of invalid goals. Two tests show what is wrong with the thesis's six-input form of P_r.
"""
from fractions import Fraction
import math

import numpy as np
import pytest

from qt_planner.mpc import (FLIGHT, TABLE_4_1, MpcParams, MpcPlanner, Target,
                            closed_loop_model, feedforward_matrix, line_reference,
                            path_reference, prediction_matrices, qr_gain, solve_normal,
                            solve_qr, target_reference, tilt_acceleration, weight_matrices)
from qt_planner.paths import path_from_config

FENCE = ((-1.0, -4.0, 0.2), (4.0, 1.0, 3.0))  # [m] a room around the thesis's test area


def model_state_tuple(x):
    """What the planner is given of the model's state x: (position, velocity, acceleration,
    jerk) with the tilt states of the attitude loop, or (position, velocity)."""
    if len(x) == 10:
        return x[:3], x[3:6], (x[6], x[7], 0.0), (x[8], x[9], 0.0)
    return x[:3], x[3:6]


def simulate(planner, start, steps, goal=None, target=None, velocity=(0.0, 0.0, 0.0),
             plant=None):
    """The receding-horizon closed loop of the model: each plan's first reference is applied to
    the exact discretization of the controlled model (or of ``plant`` = MpcParams of another
    model) for one sample time. Returns (times, states (n, model size), plans)."""
    p = planner.params
    q = p if plant is None else plant
    a, b, _ = closed_loop_model(p.dt, q.gains_xy, q.gains_z, q.gains_attitude)
    x = np.zeros(a.shape[0])
    x[:3], x[3:6] = start, velocity
    times, states, plans = [], [], []
    for k in range(steps):
        t = k * p.dt
        given = model_state_tuple(x) if plant is None else (x[:3], x[3:6])
        if target is not None:
            plan = planner.plan(t, given, target=target(t))
        else:
            plan = planner.plan(t, given, goal)
        setpoint = plan.setpoint
        x = a @ x + b @ np.concatenate([setpoint.position, setpoint.velocity])
        times.append(t + p.dt)
        states.append(x.copy())
        plans.append(plan)
        if not np.all(np.abs(x) < 1e6):
            break
    return np.array(times), np.array(states), plans


def exact_least_squares(theta, q_scale, r_scale, eps):
    """The exact solution, in rational arithmetic, of min ||Theta z - eps||_Q^2 + ||z||_R^2 with
    Q = q_scale I, R = r_scale I, taking the float data as exact numbers: a high-precision
    reference (Gauss-Jordan elimination on the normal equations, exact in Fractions)."""
    rows, n = theta.shape
    t = [[Fraction(float(v)) for v in row] for row in theta]
    e = [Fraction(float(v)) for v in eps]
    q, r = Fraction(q_scale), Fraction(r_scale)
    m = [[q * sum(t[k][i] * t[k][j] for k in range(rows)) + (r if i == j else 0)
          for j in range(n)] + [q * sum(t[k][i] * e[k] for k in range(rows))] for i in range(n)]
    for c in range(n):
        pivot = max(range(c, n), key=lambda i: abs(m[i][c]))
        m[c], m[pivot] = m[pivot], m[c]
        for i in range(n):
            if i != c and m[i][c]:
                f = m[i][c] / m[c][c]
                m[i] = [x - f * y for x, y in zip(m[i], m[c])]
    return np.array([float(m[i][n] / m[i][i]) for i in range(n)])


def one_axis_six_input_model(dt=0.1):
    """The thesis's P_r = [xi_r, xi_r'] (both free) for the x axis of the reduced model (no
    attitude loop): 2 states, 2 inputs."""
    a, b, _ = closed_loop_model(dt, gains_attitude=None)
    keep = [0, 3]
    return a[np.ix_(keep, keep)], b[np.ix_(keep, keep)]


# -- the preset and the model ----------------------------------------------------------------

def test_table_4_1_is_the_default_preset():
    """Q = 0.1, R = 0.0002, H_p = 10, H_u = 3 of Table 4.1; H_w = 1 and dt = 0.1 s added."""
    assert TABLE_4_1 == MpcParams()
    assert (TABLE_4_1.q_position, TABLE_4_1.q_velocity, TABLE_4_1.r) == (0.1, 0.1, 0.0002)
    assert (TABLE_4_1.hp, TABLE_4_1.hu, TABLE_4_1.hw, TABLE_4_1.dt) == (10, 3, 1, 0.1)
    planner = MpcPlanner()
    assert planner.q.shape == (6 * 10, 6 * 10) and planner.r.shape == (3 * 3, 3 * 3)
    assert np.allclose(np.diag(planner.q), 0.1) and np.allclose(np.diag(planner.r), 0.0002)


@pytest.mark.parametrize('attitude', [(64.0, 12.0), None])
def test_model_is_the_exact_discretization_of_the_controlled_loop(attitude):
    """x(k+1) = A x + B P_r matches a fine integration of the controlled loop with the reference
    held: x, y: xi'' = a, a'' = ka (kp (xi_r - xi) + kd (xi_r' - xi') - a) - da a'; z (and x, y
    without the attitude loop): xi'' = kp (xi_r - xi) + kd (xi_r' - xi')."""
    dt = 0.1
    a, b, c = closed_loop_model(dt, (2.25, 2.4), (4.0, 3.2), attitude)
    n = a.shape[0]
    x0 = np.array([0.3, -0.2, 1.0, 0.5, -0.1, 0.2, 0.4, -0.3, 1.0, 2.0][:n])
    u = np.array([1.0, 0.5, 1.5, 0.2, 0.0, -0.3])
    kp, kd = np.array([2.25, 2.25, 4.0]), np.array([2.4, 2.4, 3.2])

    def f(s):
        commanded = kp * (u[:3] - s[:3]) + kd * (u[3:] - s[3:6])
        if n == 6:
            return np.concatenate([s[3:6], commanded])
        acc = np.array([s[6], s[7], commanded[2]])
        jerk_rate = 64.0 * (commanded[:2] - s[6:8]) - 12.0 * s[8:10]
        return np.concatenate([s[3:6], acc, s[8:10], jerk_rate])

    x, steps = x0.copy(), 4000
    h = dt / steps
    for _ in range(steps):  # RK4
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert a @ x0 + b @ u == pytest.approx(x, abs=1e-11)
    assert c @ x == pytest.approx(x[:6])  # C selects P = [xi, xi']


def test_tilt_states_from_the_attitude():
    """a_x = g theta, a_y = -g phi at hover (x'' = +g theta, y'' = -g phi), and their rates."""
    from qt_common.conventions import GRAVITY, quaternion_from_euler
    acc, rate = tilt_acceleration(quaternion_from_euler(0.0, 0.01, 0.0), (0.0, 0.2, 0.0))
    assert acc == pytest.approx((GRAVITY * 0.01, 0.0), rel=1e-4)
    assert rate == pytest.approx((GRAVITY * 0.2, 0.0), rel=1e-3)
    acc, rate = tilt_acceleration(quaternion_from_euler(0.01, 0.0, 0.0), (0.2, 0.0, 0.0))
    assert acc == pytest.approx((0.0, -GRAVITY * 0.01), rel=1e-4)
    assert rate == pytest.approx((0.0, -GRAVITY * 0.2), rel=1e-3)


@pytest.mark.parametrize('hw', [1, 3])
def test_prediction_matrices_equal_step_by_step_simulation(hw):
    """(4.3) with ERRATA: P = Psi x(k) + Upsilon P_r(k-1) + Theta dP_r(k), where the model (4.1)
    is driven by P_r(k) = P_r(k-1) + sum of the moves (inputs held after H_u) - its input is
    the reference P_r, not the increment dP_r that (4.1) writes."""
    rng = np.random.default_rng(1)
    a, b, c = closed_loop_model(0.1)
    hp, hu = 12, 4
    psi, upsilon, theta = prediction_matrices(a, b, c, hp, hu, hw)
    x0, u_prev = rng.normal(size=10), rng.normal(size=6)
    moves = rng.normal(size=(hu, 6))
    x, u, outputs = x0.copy(), u_prev.copy(), []
    for j in range(hp):
        if j < hu:
            u = u + moves[j]  # P_r(k+j) = P_r(k+j-1) + dP_r(k+j)
        x = a @ x + b @ u     # (4.1) driven by P_r
        outputs.append(c @ x)
    expected = np.concatenate(outputs[hw - 1:])
    got = psi @ x0 + upsilon @ u_prev + theta @ moves.reshape(-1)
    assert got == pytest.approx(expected, abs=1e-12)


def test_feedforward_matrix_equals_step_by_step_simulation():
    """Gamma: a known input that takes a new value every step (the velocity reference)."""
    rng = np.random.default_rng(2)
    a, b, c = closed_loop_model(0.1)
    hp = 8
    gamma = feedforward_matrix(a, b[:, 3:], c, hp)
    v = rng.normal(size=(hp, 3))
    x, outputs = np.zeros(10), []
    for j in range(hp):
        x = a @ x + b[:, 3:] @ v[j]
        outputs.append(c @ x)
    assert gamma @ v.reshape(-1) == pytest.approx(np.concatenate(outputs), abs=1e-12)


# -- QR least squares against the normal equations ---------------------------------------

def test_qr_equals_normal_equations_on_random_well_conditioned_problems():
    """(4.18)/(4.20) by QR gives the stationary point (4.10) of J to 1e-9."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        rows, cols = rng.integers(10, 80), rng.integers(2, 10)
        theta = rng.normal(size=(rows, cols))
        q = np.diag(rng.uniform(0.1, 2.0, rows))
        r = np.diag(rng.uniform(0.01, 1.0, cols))
        eps = rng.normal(size=rows)
        assert np.linalg.cond(theta.T @ q @ theta + r) < 1e4
        assert solve_qr(theta, q, r, eps) == pytest.approx(solve_normal(theta, q, r, eps),
                                                           abs=1e-9)


def test_planner_gain_is_4_19_computed_as_4_20():
    """The planner's QR gain K (dU = K eps) equals H^-1 Theta^T Q (4.19 with ERRATA), and the
    unconstrained plan's moves are the normal-equation solution, on the Table 4.1 preset."""
    for params in (TABLE_4_1, MpcParams(hp=50, hu=5, hw=2)):
        planner = MpcPlanner(params)
        theta = planner.theta
        h = theta.T @ planner.q @ theta + planner.r
        assert planner.gain == pytest.approx(np.linalg.solve(h, theta.T @ planner.q),
                                             abs=1e-9)
        eps = np.random.default_rng(4).normal(size=theta.shape[0])
        assert planner.gain @ eps == pytest.approx(
            solve_normal(theta, planner.q, planner.r, eps), abs=1e-9)
    # and the plan itself: the first move P_r(k) - P_r(k-1) is the first block of (4.10)
    planner = MpcPlanner()
    state = ((0.0, -3.0, 0.5), (0.1, 0.0, 0.0), (0.2, -0.1, 0.0), (0.5, 0.3, 0.0))
    x = planner.model_state(state)
    plan = planner.plan(0.0, state, (0.0, -2.0, 0.5))
    desired = np.hstack([plan.desired_positions, plan.desired_velocities]).reshape(-1)
    v = plan.velocities.reshape(-1)
    eps = desired - planner.psi @ x - planner.upsilon @ x[:3] - planner.gamma @ v
    moves = solve_normal(planner.theta, planner.q, planner.r, eps)
    assert np.array(plan.setpoint.position) - x[:3] == pytest.approx(moves[:3], abs=1e-9)


def test_qr_stays_accurate_where_the_normal_equations_lose_digits():
    """The thesis's warning under (4.11): with Theta ill-conditioned, H squares its condition
    number. The thesis's six-input P_r makes Theta rank-deficient (test below); with a small R
    (2^-40) cond(H) ~ 1e12. Against the exact rational solution, QR keeps >= 10 digits, the
    normal equations (4.10) keep only ~4."""
    a, b = one_axis_six_input_model()
    _, _, theta = prediction_matrices(a, b, np.eye(2), 10, 3)
    q_scale, r_scale = 0.25, 2.0 ** -40  # exact square roots 1/2, 2^-20: no rounding in S_Q, S_R
    q, r = q_scale * np.eye(theta.shape[0]), r_scale * np.eye(theta.shape[1])
    assert np.linalg.cond(theta.T @ q @ theta + r) > 1e11
    rng = np.random.default_rng(5)
    errors_qr, errors_normal = [], []
    for _ in range(5):
        eps = theta @ rng.normal(size=theta.shape[1])  # a trajectory the model can follow
        exact = exact_least_squares(theta, q_scale, r_scale, eps)
        scale = np.linalg.norm(exact)
        errors_qr.append(np.linalg.norm(solve_qr(theta, q, r, eps) - exact) / scale)
        errors_normal.append(np.linalg.norm(solve_normal(theta, q, r, eps) - exact) / scale)
    assert max(errors_qr) < 1e-10
    assert min(errors_normal) > 1e-7
    assert min(errors_normal) > 1e3 * max(errors_qr)


def test_thesis_six_input_reference_makes_theta_rank_deficient():
    """Thesis error beyond ERRATA: with P_r = [xi_r, xi_r'] both free (dP_r in R^6 of (4.1)),
    the two halves enter the closed loop only through kp xi_r + kd xi_r', so B's velocity
    columns are kd/kp times its position columns, Theta has half its rank, and H = Theta^T Q
    Theta + R is invertible only through R: the solution in that direction is set by R alone."""
    a, b, c = closed_loop_model(0.1)
    for axis, (kp, kd) in enumerate([(2.25, 2.4), (2.25, 2.4), (4.0, 3.2)]):
        assert b[:, 3 + axis] == pytest.approx(b[:, axis] * kd / kp, abs=1e-14)
    _, _, theta = prediction_matrices(a, b, c, 10, 3)
    assert theta.shape == (60, 18) and np.linalg.matrix_rank(theta) == 9
    q, r = weight_matrices(0.1 * np.eye(6), 0.0002 * np.eye(6), 10, 3)
    eigenvalues = np.linalg.eigvalsh(theta.T @ q @ theta + r)
    assert np.sum(np.isclose(eigenvalues, 0.0002, rtol=1e-6)) == 9
    # ours: the position reference alone, full column rank
    planner = MpcPlanner()
    assert np.linalg.matrix_rank(planner.theta) == planner.theta.shape[1] == 9


def target_at(t, velocity, start=(0.0, 0.0, 1.0)):
    """A target moving at constant ``velocity`` from ``start``: its position at time(s) t."""
    return np.asarray(start) + np.asarray(t, float).reshape(-1, 1) * velocity \
        if np.ndim(t) else np.asarray(start) + t * np.asarray(velocity)


def test_thesis_six_input_reference_drifts_while_ours_does_not():
    """Thesis error beyond ERRATA, in closed loop: with both halves of P_r free and only their
    increments weighted, following a target at 1 m/s makes the velocity reference grow by
    ~0.5 m/s every second (and the position reference fall behind), though the vehicle tracks.
    Ours (the velocity reference is the path's velocity) keeps it at the target's 1 m/s."""
    p = TABLE_4_1
    a, b, c = closed_loop_model(p.dt)
    psi, upsilon, theta = prediction_matrices(a, b, c, p.hp, p.hu)
    q, r = weight_matrices(0.1 * np.eye(6), p.r * np.eye(6), p.hp, p.hu)
    gain = qr_gain(theta, q, r)
    target_velocity = np.array([1.0, 0.0, 0.0])
    x = np.zeros(10)
    x[2] = 1.0
    u = np.concatenate([x[:3], np.zeros(3)])
    steps = p.dt * np.arange(1, p.hp + 1)[:, None]
    for k in range(600):  # 60 s
        t = k * p.dt
        desired = np.hstack([target_at(t + steps, target_velocity),
                             np.tile(target_velocity, (p.hp, 1))]).reshape(-1)
        u = u + (gain @ (desired - psi @ x - upsilon @ u))[:6]
        x = a @ x + b @ u
    assert np.linalg.norm(x[:3] - target_at(60.0, target_velocity)) < 0.05  # it tracks...
    assert u[3] > 20.0  # ...with a velocity reference of 30 m/s for a 1 m/s target
    assert u[0] - x[0] < -20.0  # and a position reference 30 m behind the vehicle
    planner = MpcPlanner()
    _, states, plans = simulate(planner, (0.0, 0.0, 1.0), 600,
                                target=lambda t: (target_at(t, target_velocity), target_velocity))
    assert plans[-1].setpoint.velocity == pytest.approx((1.0, 0.0, 0.0))
    assert abs(plans[-1].setpoint.position[0] - states[-2][0]) < 0.1


# -- references ------------------------------------------------------------------------------

def test_line_reference_runs_at_the_speed_and_stops_on_the_goal():
    positions, velocities = line_reference((0.0, -3.0, 0.5), (0.0, -2.0, 0.5), 0.4, 0.1, 30)
    steps = np.diff(np.vstack([(0.0, -3.0, 0.5), positions]), axis=0)
    moving = np.linalg.norm(steps, axis=1)
    assert moving[:24] == pytest.approx(0.04)  # 1 m at 0.4 m/s: 2.5 s = 25 steps
    assert positions[-1] == pytest.approx((0.0, -2.0, 0.5))
    assert np.all(positions[24:] == positions[-1])
    assert velocities[0] == pytest.approx((0.0, 0.4, 0.0))
    assert np.all(velocities[25:] == 0.0)
    # a goal within the first step: on it at once, at rest
    positions, velocities = line_reference((0.0, 0.0, 1.0), (0.01, 0.0, 1.0), 1.0, 0.1, 5)
    assert positions == pytest.approx(np.tile((0.01, 0.0, 1.0), (5, 1)))
    assert np.all(velocities == 0.0)


def test_target_reference_chases_then_follows_the_constant_velocity_prediction():
    positions, velocities = target_reference((0.0, 0.0, 1.0), (1.0, 0.0, 1.0), (1.0, 0.0, 0.0),
                                             2.0, 0.1, 30)
    # the gap of 1 m closes at 2 - 1 m/s: caught after 1 s (step 10)
    assert positions[4] == pytest.approx((1.0, 0.0, 1.0))  # 0.5 s at 2 m/s along x
    assert velocities[4] == pytest.approx((2.0, 0.0, 0.0))
    assert positions[20] == pytest.approx((1.0 + 2.1, 0.0, 1.0))
    assert velocities[20] == pytest.approx((1.0, 0.0, 0.0))
    # a prediction that leaves the geofence waits on it
    positions, velocities = target_reference((0.0, 0.0, 1.0), (3.5, 0.0, 1.0), (1.0, 0.0, 0.0),
                                             10.0, 0.1, 10, FENCE)
    assert positions[-1] == pytest.approx((4.0, 0.0, 1.0)) and velocities[-1][0] == 0.0


# -- the constrained variant -----------------------------------------------------------------

def bound_violation(plan, params):
    """The largest amount by which ``plan`` exceeds a bound (<= 0: all held)."""
    lo, hi = (np.asarray(b) for b in params.geofence)
    return max(float((np.abs(plan.predicted_velocities) - params.max_velocity).max()),
               float((np.abs(plan.accelerations) - params.max_acceleration).max()),
               float((np.abs(plan.commanded_accelerations) - params.max_acceleration).max()),
               float((plan.predicted_positions - hi).max()),
               float((lo - plan.predicted_positions).max()),
               float((plan.positions - hi).max()), float((lo - plan.positions).max()))


def test_constrained_solution_respects_every_bound_on_random_cases():
    """Random rooms, bounds, horizons, speeds and goals (many on a wall), from moving starts:
    at every replanning step, every bound on the predicted velocities, the accelerations, the
    predicted positions and the references holds to 1e-6, where the unconstrained solution
    from the same state breaks one in most steps. The few steps flagged infeasible (a receding
    horizon does not guarantee that the next problem is feasible) are infeasible indeed (an LP
    finds no point), and their softened plan misses the bounds by centimetres at most."""
    from scipy.optimize import linprog
    rng = np.random.default_rng(6)
    steps = violated_unconstrained = infeasible = 0
    worst = -math.inf
    for _ in range(25):
        lo = rng.uniform(-4.0, 0.0, 3)
        lo[2] = rng.uniform(0.1, 0.5)
        hi = lo + rng.uniform(2.0, 6.0, 3)
        bounds = dict(hp=int(rng.choice([10, 20, 50])), hu=int(rng.integers(1, 6)),
                      speed=float(rng.uniform(0.5, 3.0)), max_velocity=rng.uniform(0.5, 2.0, 3),
                      max_acceleration=rng.uniform(1.0, 4.0, 3), geofence=(lo, hi))
        constrained = MpcPlanner(MpcParams(constrained=True, **bounds))
        free = MpcPlanner(MpcParams(**bounds))
        params = constrained.params
        a, b, _ = closed_loop_model(params.dt)
        x = np.zeros(10)
        x[:3] = rng.uniform(lo, hi)
        x[3:6] = 0.3 * rng.uniform(-1, 1, 3) * params.max_velocity
        for k in range(30):
            if k % 10 == 0:
                goal = rng.uniform(lo, hi)
                face = rng.integers(3)
                goal[face] = (lo, hi)[rng.integers(2)][face]
            free.reference, free.velocity_reference = (constrained.reference,
                                                       constrained.velocity_reference)
            free._predicted_next = constrained._predicted_next
            unconstrained = free.plan(k * params.dt, model_state_tuple(x), goal)
            plan = constrained.plan(k * params.dt, model_state_tuple(x), goal)
            assert plan.constrained
            violation = bound_violation(plan, params)
            if plan.feasible:
                worst = max(worst, violation)
            else:
                infeasible += 1
                g, h = constrained.last_bounds
                lp = linprog(np.zeros(g.shape[1]), A_ub=g, b_ub=h,
                             bounds=[(None, None)] * g.shape[1])
                assert lp.status == 2  # infeasible
                assert violation < 0.05
            violated_unconstrained += bound_violation(unconstrained, params) > 1e-6
            steps += 1
            setpoint = plan.setpoint
            x = a @ x + b @ np.concatenate([setpoint.position, setpoint.velocity])
    assert worst <= 1e-6
    assert infeasible <= 0.02 * steps
    assert violated_unconstrained > 0.5 * steps


def test_constrained_equals_unconstrained_when_no_bound_is_active():
    """Bounds far away: the QP's solution is the QR least-squares one."""
    loose = dict(max_velocity=100.0, max_acceleration=1000.0,
                 geofence=((-100.0, -100.0, -100.0), (100.0, 100.0, 100.0)))
    qp = MpcPlanner(MpcParams(constrained=True, **loose))
    ls = MpcPlanner(MpcParams(**loose))
    state = ((0.0, 0.0, 1.0), (0.2, -0.1, 0.0))
    a = qp.plan(0.0, state, (3.0, -2.0, 2.0))
    b = ls.plan(0.0, state, (3.0, -2.0, 2.0))
    assert a.positions == pytest.approx(b.positions, abs=1e-6)
    assert a.predicted_positions == pytest.approx(b.predicted_positions, abs=1e-6)


def test_table_4_1_weights_command_hard_starts_that_the_bounds_tame():
    """With Table 4.1's R/Q = 0.002 the unconstrained plan starts a 1 m/s line with a position
    reference metres ahead: linear_feedback then asks for more than 1 g horizontally (a tilt
    above 45 degrees). The constrained variant's first reference asks for much less, and its
    plan keeps its 2 m/s^2."""
    state = ((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    kp, kd = TABLE_4_1.gains_xy

    def commanded(plan):  # what linear_feedback asks of the tilt at once, |a_r| horizontal
        s = plan.setpoint
        e = kp * (np.array(s.position) - state[0]) + kd * (np.array(s.velocity) - state[1])
        return np.linalg.norm(e[:2])

    plan = MpcPlanner().plan(0.0, state, (3.0, -2.0, 2.0))
    assert commanded(plan) > 9.81
    bounded = MpcPlanner(MpcParams(constrained=True, max_acceleration=2.0, max_velocity=1.5,
                                   geofence=FENCE)).plan(0.0, state, (3.0, -2.0, 2.0))
    assert commanded(bounded) <= 2.0 * math.sqrt(2.0) + 1e-6  # 2 m/s^2 on x and on y
    assert np.abs(bounded.accelerations).max() <= 2.0 + 1e-6
    assert np.abs(bounded.commanded_accelerations).max() <= 2.0 + 1e-6


def test_infeasible_bounds_are_softened_and_the_references_stay_in_the_fence():
    """A vehicle already faster than the velocity bound, heading at a wall: no plan meets every
    bound; the planner still returns one, flagged not feasible, with references in the fence."""
    planner = MpcPlanner(MpcParams(constrained=True, max_velocity=0.5, max_acceleration=1.0,
                                   geofence=FENCE))
    plan = planner.plan(0.0, ((3.9, 0.0, 1.0), (2.0, 0.0, 0.0)), (3.0, 0.0, 1.0))
    assert not plan.feasible
    lo, hi = FENCE
    assert np.all(plan.positions >= np.array(lo) - 1e-6)
    assert np.all(plan.positions <= np.array(hi) + 1e-6)
    assert plan.predicted_velocities[-1][0] < 1.0  # braking


# -- closed loop -----------------------------------------------------------------------------

@pytest.mark.parametrize('start, goal', [
    ((0.0, -3.0, 0.5), (0.0, -2.0, 0.5)),   # Table 4.1's x_i, y_i -> x_f, y_f
    ((0.0, 0.0, 1.0), (3.0, -2.0, 2.0)),    # a 3-D step
    ((1.5, 0.0, 0.5), (1.5, 0.0, 2.5)),     # a climb from the hold position of 4.1.1
])
@pytest.mark.parametrize('speed', [0.5, 1.0, 2.0])
@pytest.mark.parametrize('constrained', [False, True])
def test_step_goal_is_reached_without_overshoot(start, goal, speed, constrained):
    """No disturbance: the modelled vehicle reaches the goal (1 cm) and overshoots it by less
    than 5 % of the step, along the step and on every axis."""
    extra = dict(constrained=True, max_velocity=1.5, max_acceleration=2.0,
                 geofence=FENCE) if constrained else {}
    planner = MpcPlanner(MpcParams(speed=speed, **extra))
    start, goal = np.asarray(start), np.asarray(goal)
    distance = np.linalg.norm(goal - start)
    steps = int((distance / min(speed, 1.5) + 6.0) / planner.params.dt)
    _, states, plans = simulate(planner, start, steps, goal)
    direction = (goal - start) / distance
    along = (states[:, :3] - start) @ direction
    assert along.max() - distance < 0.05 * distance
    for axis in range(3):
        step = goal[axis] - start[axis]
        if step:
            beyond = (states[:, axis] - goal[axis]) * np.sign(step)
            assert beyond.max() < 0.05 * abs(step)
    assert np.linalg.norm(states[-1, :3] - goal) < 0.01
    assert all(plan.feasible for plan in plans)


@pytest.mark.parametrize('constrained', [False, True])
def test_moving_target_is_kept_within_half_a_metre(constrained):
    """A ground target at 1 m/s on a straight line, the vehicle 1.5 m above it (offset) starting
    3 m away at rest: after convergence the modelled vehicle stays within 0.5 m horizontally;
    the constant-velocity prediction does better than chasing the target as a static goal."""
    extra = dict(constrained=True, max_velocity=2.5, max_acceleration=3.0,
                 geofence=((-50.0, -50.0, 0.2), (50.0, 50.0, 5.0))) if constrained else {}
    params = MpcParams(speed=2.0, target_offset=(0.0, 0.0, 1.5), **extra)
    velocity = np.array([math.cos(0.5), math.sin(0.5), 0.0])  # 1 m/s
    start = np.array([-1.0, 2.0, 0.0])

    def target(t):
        return Target(start + t * velocity, velocity)

    times, states, plans = simulate(MpcPlanner(params), (2.0, -1.0, 1.0), 400, target=target)
    after = times >= 10.0
    where = np.array([target(t).position[:2] for t in times[after]])
    gap = np.linalg.norm(states[after, :2] - where, axis=1)
    assert gap.max() < 0.5
    assert abs(states[-1, 2] - 1.5) < 0.05
    assert all(plan.feasible for plan in plans)
    _, static_states, _ = simulate(MpcPlanner(params), (2.0, -1.0, 1.0), 400,
                                   target=lambda t: Target(target(t).position, (0.0, 0.0, 0.0)))
    static_gap = np.linalg.norm(static_states[after, :2] - where, axis=1)
    assert gap.max() < 0.5 * static_gap.max()


def test_the_attitude_loop_must_be_in_the_model():
    """Why (4.1) keeps the attitude states (the thesis's x is 12-dimensional): a planner whose
    model takes the attitude loop as instantaneous (state P alone), flown on the linear cascade
    of linear_feedback (attitude loop 8 rad/s), diverges with Table 4.1's weights; with the
    attitude states in the model it is the model, and the goal is reached."""
    cascade = MpcParams()
    reduced = MpcPlanner(MpcParams(gains_attitude=None))
    _, states, _ = simulate(reduced, (0.0, -3.0, 0.5), 150, (0.0, -2.0, 0.5), plant=cascade)
    assert np.abs(states[:, 1] + 2.0).max() > 10.0
    _, states, _ = simulate(MpcPlanner(cascade), (0.0, -3.0, 0.5), 150, (0.0, -2.0, 0.5))
    assert np.abs(states[-1, :3] - (0.0, -2.0, 0.5)).max() < 1e-3


def fly(params, start, steps, goal=None, target=None):
    """The planner on the simulated AR.Drone 2.0: qt_sim's rigid body with motor lag and drag at
    1 kHz, qt_control's linear_feedback at 500 Hz and the clip allocator, the planner at 1/dt,
    fed the vehicle state. Returns (times, positions) at the replanning steps."""
    from qt_common.state import VehicleState
    from qt_common.vehicle import load_vehicle
    from qt_control.allocation import MotorAllocator
    from qt_control.law import Reference
    from qt_control.linear_feedback import LinearFeedback
    from qt_sim.dynamics import Quadrotor, commanded_rotor_speeds
    vehicle = load_vehicle('ardrone2')
    sim = Quadrotor(vehicle, position=start, ground=False)
    sim.set_state(rotor_speeds=commanded_rotor_speeds(vehicle, (vehicle.hover_command,) * 4))
    law, allocator, planner = LinearFeedback(vehicle), MotorAllocator(vehicle), MpcPlanner(params)
    per_plan = int(round(params.dt / 1e-3))
    command, times, positions = (vehicle.hover_command,) * 4, [], []
    for k in range(steps * per_plan):
        if k % 2 == 0:
            t = k * 1e-3
            state = VehicleState(0, sim.position, sim.velocity, sim.quaternion,
                                 sim.angular_velocity)
            if k % per_plan == 0:
                plan = planner.plan(t, state, goal) if target is None \
                    else planner.plan(t, state, target=target(t))
                s = plan.setpoint
                reference = Reference(s.position, s.velocity, s.acceleration, 0.0, 0.0)
                times.append(t)
                positions.append(sim.position)
            out = law.update(state, reference)
            command = allocator.allocate((out.thrust, *out.torque), 'clip').command
        sim.step(1e-3, command)
    return np.array(times), np.array(positions)


def test_the_flight_preset_flies_the_simulated_ardrone():
    """Beyond the model: on qt_sim's AR.Drone with linear_feedback (tilt, motor lag, drag and
    actuator limits unmodelled), the FLIGHT preset reaches a 3-D step goal with < 5 % overshoot
    and follows a 1 m/s ground target, 1.5 m above it, within 0.5 m horizontally."""
    start, goal = np.array([0.0, 0.0, 1.0]), np.array([3.0, -2.0, 2.0])
    _, positions = fly(FLIGHT, start, 100, goal)
    distance = np.linalg.norm(goal - start)
    along = (positions - start) @ ((goal - start) / distance)
    assert along.max() - distance < 0.05 * distance
    assert np.linalg.norm(positions[-1] - goal) < 0.02
    velocity = np.array([math.cos(0.5), math.sin(0.5), 0.0])
    origin = np.array([-1.0, 2.0, 0.0])
    params = MpcParams(r=FLIGHT.r, speed=2.0, target_offset=(0.0, 0.0, 1.5))
    times, positions = fly(params, (2.0, -1.0, 1.0), 200,
                           target=lambda t: Target(origin + t * velocity, velocity))
    after = times >= 10.0
    gap = np.linalg.norm(positions[after, :2] - (origin + times[after, None] * velocity)[:, :2],
                         axis=1)
    assert gap.max() < 0.5
    assert abs(positions[-1, 2] - 1.5) < 0.05


# -- following a path (section 4.1.1) -------------------------------------------------------

# the helix of the ch4_mpc_helix scenario, started at 5 s: 1.5 m circle at 0.4 rad/s (0.6 m/s),
# climbing 0.5 -> 2 m in 17 s and back to 0.5 m in 24 s
HELIX = {'kind': 'vertical_helix', 'center': [0.0, 0.0], 'radius': 1.5, 'omega': 0.4,
         'heights': [[0.0, 0.5], [17.0, 2.0], [41.0, 0.5]], 'start': 5.0}


def test_path_reference_is_the_path_at_the_horizon_times_or_the_line_back_to_it():
    """On the path, P_d is the path sampled at t + i dt (i = 1 .. H_p) with its velocity; far
    off it, the line toward those points at ``speed``; before the start, the first point."""
    path = path_from_config(HELIX)
    dt, hp, t = 0.1, 10, 12.0
    on = path.at(t).position
    positions, velocities = path_reference(on, path, t, 1.0, dt, hp)
    for i in range(hp):
        sample = path.at(t + dt * (i + 1))
        assert np.allclose(positions[i], sample.position)
        assert np.allclose(velocities[i], sample.velocity)
    off = np.asarray(on) + (0.0, 0.0, 3.0)  # 3 m above: out of reach in 1 s at 1 m/s
    positions, velocities = path_reference(off, path, t, 1.0, dt, hp)
    reach = np.linalg.norm(positions - off, axis=1)
    assert np.allclose(reach, 0.1 * np.arange(1, hp + 1))  # 1 m/s from where it is
    assert np.allclose(np.linalg.norm(velocities, axis=1), 1.0)
    assert velocities[0][2] < -0.9  # down toward the path
    positions, velocities = path_reference((1.5, 0.0, 0.0), path, 0.0, 1.0, dt, hp)
    assert np.allclose(positions[-1], (1.5, 0.0, 0.5))  # the hold point, reached in 0.5 s
    assert np.allclose(velocities[-1], 0.0)


def test_the_model_follows_the_helix_through_the_planner():
    """The receding-horizon loop of the model along the helix: it holds the first point before
    the start and then stays within 5 cm of the path (the plans' tilt lag on the circle)."""
    path = path_from_config(HELIX)
    times, states, plans = simulate(MpcPlanner(FLIGHT), (1.5, 0.0, 0.0), 300,
                                    target=lambda t: path)
    before = (times > 3.0) & (times <= 4.0)  # after take-off; the horizon reaches 5 s at 4 s
    assert np.abs(states[before, :3] - (1.5, 0.0, 0.5)).max() < 0.01
    error = np.linalg.norm(states[:, :3] - [path.at(t).position for t in times], axis=1)
    assert error[times > 8.0].max() < 0.05, error[times > 8.0].max()
    assert plans[-1].goal == pytest.approx(path.at(times[-1] - FLIGHT.dt).position)


def test_the_flight_preset_follows_the_helix_on_the_simulated_ardrone():
    """On qt_sim's AR.Drone with linear_feedback, the planner fed the path keeps the vehicle
    within 0.1 m of the helix once on it (no wind: the error is the lag on the circle)."""
    path = path_from_config(HELIX)
    times, positions = fly(FLIGHT, (1.5, 0.0, 0.5), 250, target=lambda t: path)
    error = np.linalg.norm(positions - [path.at(t).position for t in times], axis=1)
    assert error[times > 8.0].max() < 0.1, error[times > 8.0].max()


def test_a_path_leaving_the_geofence_is_rejected_and_the_last_plan_kept():
    path = path_from_config(dict(HELIX, center=[3.0, 0.0]))  # from x = 4.5 m, outside
    planner = MpcPlanner(MpcParams(geofence=FENCE))
    state = ((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    first = planner.plan(0.0, state, (1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match='outside the geofence'):
        planner.plan(0.1, state, target=path)
    assert planner.last_plan is first


# -- invalid input ---------------------------------------------------------------------------

@pytest.mark.parametrize('goal, words', [
    ((math.nan, 0.0, 1.0), 'finite'),
    ((0.0, math.inf, 1.0), 'finite'),
    ((0.0, 1.0), 'finite'),
    ((10.0, 0.0, 1.0), 'outside the geofence'),
    ((0.0, 0.0, 0.0), 'outside the geofence'),
])
def test_invalid_goals_are_rejected_and_the_last_plan_kept(goal, words):
    planner = MpcPlanner(MpcParams(geofence=FENCE))
    state = ((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    first = planner.plan(0.0, state, (1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match=words):
        planner.plan(0.1, state, goal)
    assert planner.last_plan is first
    again = planner.plan(0.1, state)  # no goal: on toward the last valid one
    assert again.goal == (1.0, 0.0, 1.0)


@pytest.mark.parametrize('target, words', [
    (Target((math.nan, 0.0, 0.0), (1.0, 0.0, 0.0)), 'finite'),
    (Target((0.0, 0.0, 0.0), (1.0, math.inf, 0.0)), 'finite'),
    (Target((9.0, 0.0, 0.0), (1.0, 0.0, 0.0)), 'outside the geofence'),
])
def test_invalid_targets_are_rejected_and_the_last_plan_kept(target, words):
    planner = MpcPlanner(MpcParams(geofence=FENCE, target_offset=(0.0, 0.0, 1.0)))
    state = ((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    first = planner.plan(0.0, state, target=Target((0.0, 0.0, 0.0), (0.5, 0.0, 0.0)))
    with pytest.raises(ValueError, match=words):
        planner.plan(0.1, state, target=target)
    assert planner.last_plan is first


def test_other_invalid_input_is_rejected():
    with pytest.raises(ValueError, match='no goal'):
        MpcPlanner().plan(0.0, ((0.0, 0.0, 1.0), (0.0, 0.0, 0.0)))
    with pytest.raises(ValueError, match='state'):
        MpcPlanner().plan(0.0, ((0.0, math.nan, 1.0), (0.0, 0.0, 0.0)), (1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match='not both'):
        MpcPlanner().plan(0.0, ((0.0, 0.0, 1.0), (0.0, 0.0, 0.0)), (1.0, 0.0, 1.0),
                          target=Target((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    for bad in (dict(hu=11), dict(hw=0), dict(r=0.0), dict(dt=-0.1), dict(speed=math.nan),
                dict(max_velocity=-1.0), dict(geofence=((0, 0, 0), (1, -1, 1))),
                dict(constrained=True), dict(gains_xy=(0.0, 1.0))):
        with pytest.raises(ValueError):
            MpcParams(**bad)


def test_accepts_a_vehicle_state():
    """The state may be a qt_common VehicleState (position, velocity in map)."""
    from qt_common.state import VehicleState
    state = VehicleState(0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0),
                         (0.0, 0.0, 0.0))
    plan = MpcPlanner().plan(0.0, state, (1.0, 0.0, 1.0))
    assert plan.times[0] == 0.0 and len(plan.positions) == TABLE_4_1.hp
    assert plan.setpoint.position[0] > 0.0

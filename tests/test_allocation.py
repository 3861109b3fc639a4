"""The motor allocation core qt_control.allocation: inverse, clip, thesis_qp (5.16)-(5.22) with
the ERRATA fixes, and wrench_qp (no ROS needed).

The QP solutions are checked against independent formulations written here from the vehicle's
effectiveness matrix: a brute-force grid and the KKT conditions for thesis_qp, scipy's bounded
least squares for wrench_qp.
"""
import itertools

import numpy as np
import pytest
from scipy.optimize import lsq_linear, minimize, nnls

from qt_common.conventions import GRAVITY
from qt_common.vehicle import effectiveness_matrix, load_vehicle
from qt_control.allocation import (
    BOUNDED_MODES, DEFAULT_EPSILON, DEFAULT_REGULARIZATION, DEFAULT_THESIS_WEIGHTS,
    DEFAULT_WRENCH_WEIGHTS, MODES, AllocationError, MotorAllocator)

VEHICLE = load_vehicle('ardrone2')
F_MAX = VEHICLE.max_rotor_thrust
WEIGHT = VEHICLE.mass * GRAVITY
QP_MODES = ('thesis_qp', 'wrench_qp')


def command_matrix(effectiveness=(1.0, 1.0, 1.0, 1.0)):
    """c -> wrench, straight from the vehicle module (the one allocation matrix)."""
    return effectiveness_matrix(VEHICLE, effectiveness) * F_MAX


def normalization():
    """Per-motor command per unit of each wrench component (nominal vehicle)."""
    return np.abs(np.linalg.inv(command_matrix())).mean(axis=0)


def random_wrenches(seed, count, low=-0.6, high=1.6, effectiveness=(1.0, 1.0, 1.0, 1.0)):
    """Wrenches of random commands in [low, high]^4: inside and outside the feasible set."""
    rng = np.random.default_rng(seed)
    commands = rng.uniform(low, high, size=(count, 4))
    return commands @ command_matrix(effectiveness).T


# ------------------------------------------------------------------ bounds and basic behaviour
@pytest.mark.parametrize('mode', BOUNDED_MODES)
@pytest.mark.parametrize('give_up_yaw', [False, True])
def test_every_bounded_mode_keeps_every_motor_bound(mode, give_up_yaw):
    """Given 400 seeded random wrenches, about half of them outside the feasible set,
    When each bounded mode allocates them (with and without giving up yaw),
    Then every command is finite and within [0, 1] to 1e-9."""
    allocator = MotorAllocator(VEHICLE, give_up_yaw=give_up_yaw)
    wrenches = np.vstack((random_wrenches(1, 200), random_wrenches(2, 200, 0.0, 1.0)))
    outside = 0
    for wrench in wrenches:
        allocation = allocator.allocate(wrench, mode)
        command = np.array(allocation.command)
        assert np.all(np.isfinite(command))
        assert command.min() >= -1e-9 and command.max() <= 1.0 + 1e-9
        assert allocation.bounded
        assert np.all(np.isfinite(allocation.scale))
        outside += any(allocation.saturated)
    assert outside >= 150


def test_inverse_is_exact_and_unbounded():
    """Given random wrenches, when mode inverse allocates them, then the command is the exact
    inverse (H_n c = u to 1e-12 relative), it leaves [0, 1] for wrenches outside the feasible
    set, and Allocation.bounded says so."""
    allocator = MotorAllocator(VEHICLE)
    H = command_matrix()
    left = 0
    for wrench in random_wrenches(3, 100):
        allocation = allocator.allocate(wrench, 'inverse')
        command = np.array(allocation.command)
        assert H @ command == pytest.approx(wrench, rel=1e-12, abs=1e-12)
        assert command == pytest.approx(allocation.wanted, abs=0)
        assert allocation.bounded is False
        assert allocation.scale == (1.0, 1.0, 1.0, 1.0)
        left += command.min() < 0 or command.max() > 1
    assert left > 50


def test_clip_clips_each_motor_of_the_inverse():
    """Given a wrench that saturates two motors, when mode clip allocates it, then each command
    is the wanted one clipped to [0, 1] and the saturated motors are flagged."""
    allocator = MotorAllocator(VEHICLE)
    wrench = command_matrix() @ np.array([1.3, 0.4, -0.2, 0.7])
    allocation = allocator.allocate(wrench, 'clip')
    assert allocation.command == pytest.approx((1.0, 0.4, 0.0, 0.7), abs=1e-12)
    assert allocation.saturated == (True, False, True, False)
    assert allocation.wanted == pytest.approx((1.3, 0.4, -0.2, 0.7), abs=1e-12)


@pytest.mark.parametrize('mode', QP_MODES)
@pytest.mark.parametrize('shortcut', [True, False])
def test_qp_modes_return_the_unbounded_solution_when_it_is_feasible(mode, shortcut):
    """Given 100 random wrenches whose exact inverse is within the bounds,
    When a QP mode allocates them (through the feasibility shortcut, and through the solver
    with the shortcut and warm start switched off),
    Then the command equals the exact inverse to 1e-6 and thesis_qp's delta is 1 to 1e-6."""
    allocator = MotorAllocator(VEHICLE, shortcut=shortcut, warm_start=shortcut)
    for wrench in random_wrenches(4, 100, 0.02, 0.98):
        allocation = allocator.allocate(wrench, mode)
        assert allocation.command == pytest.approx(allocation.wanted, abs=1e-6)
        assert allocation.scale == pytest.approx((1.0,) * 4, abs=1e-6)
        assert allocation.path == ('shortcut' if shortcut else 'solver')


def test_hover_is_allocated_to_the_hover_command_in_every_mode():
    """Given the hover wrench [m g, 0, 0, 0], when every mode allocates it, then each rotor gets
    the vehicle's hover command and the wrench produced is the hover wrench."""
    allocator = MotorAllocator(VEHICLE)
    for mode in MODES:
        allocation = allocator.allocate((WEIGHT, 0.0, 0.0, 0.0), mode)
        assert allocation.command == pytest.approx((VEHICLE.hover_command,) * 4, abs=1e-12)
        assert allocation.wrench == pytest.approx((WEIGHT, 0.0, 0.0, 0.0), abs=1e-12)


# ------------------------------------------------------------------ priorities (wrench_qp)
@pytest.mark.parametrize('mode', QP_MODES)
@pytest.mark.parametrize('thrust_fraction', [0.5, 0.9, 1.0])
def test_qp_modes_keep_thrust_and_roll_pitch_and_sacrifice_yaw(mode, thrust_fraction):
    """Given a large yaw torque request (3x what the motors can give) at 50 %, 90 % and 100 % of
    the full thrust, with a small roll and pitch torque below full thrust,
    When wrench_qp (W = 1, 1, 1, 1e-3) or thesis_qp (Q = W^2) allocates it,
    Then thrust and roll/pitch torques are delivered within 1e-3 relative to the request
    (1e-6 N m absolute for a zero request) while the yaw torque is less than a third of the
    request; clip, for comparison, loses more than 1 % of the thrust or of the roll torque."""
    allocator = MotorAllocator(VEHICLE)
    roll_pitch = (0.02, -0.015) if thrust_fraction < 1 else (0.0, 0.0)
    max_yaw = 2 * F_MAX * VEHICLE.torque_to_thrust
    wrench = np.array([thrust_fraction * 4 * F_MAX, *roll_pitch, 3 * max_yaw])
    allocation = allocator.allocate(wrench, mode)
    delivered = np.array(allocation.wrench)
    assert delivered[0] == pytest.approx(wrench[0], rel=1e-3)
    for axis in (1, 2):
        assert abs(delivered[axis] - wrench[axis]) <= max(1e-3 * abs(wrench[axis]), 1e-6)
    assert delivered[3] < wrench[3] / 3
    clipped = np.array(allocator.allocate(wrench, 'clip').wrench)
    assert (clipped[0] < 0.99 * wrench[0]
            or abs(clipped[1] - wrench[1]) > 0.01 * abs(wrench[1]))


def test_give_up_yaw_keeps_thrust_and_roll_pitch_when_four_axis_hover_is_impossible():
    """Given LoE 60 % on M1 (beyond the 1 - 1/(T/W) ~ 50 % limit of four-axis hover), so that
    the exact inverse of the hover wrench asks M1 for more than full thrust,
    When wrench_qp and thesis_qp allocate the hover wrench with give_up_yaw,
    Then both deliver the hover thrust and zero roll/pitch torque to 1e-6 within the bounds,
    and a yaw torque appears (the vehicle spins); thesis_qp reports delta_yaw = 0."""
    effectiveness = (0.4, 1.0, 1.0, 1.0)
    allocator = MotorAllocator(VEHICLE, effectiveness, give_up_yaw=True)
    hover = (WEIGHT, 0.0, 0.0, 0.0)
    assert max(allocator.wanted_commands(hover)) > 1.0
    H = command_matrix(effectiveness)
    for mode in QP_MODES:
        allocation = allocator.allocate(hover, mode)
        command = np.array(allocation.command)
        assert command.min() >= 0.0 and command.max() <= 1.0
        delivered = H @ command
        assert delivered[:3] == pytest.approx(hover[:3], abs=1e-6)
        assert abs(delivered[3]) > 0.01
    assert allocator.allocate(hover, 'thesis_qp').scale[3] == 0.0


@pytest.mark.parametrize('name', ['ardrone2', 'ardrone2_h60'])
def test_one_rotor_loe_limits_of_hover_are_one_minus_h_and_twice_that_spinning(name):
    """The feasibility arithmetic of docs/ERRATA.md ("Vehicle"), for hover at h of each rotor's
    full thrust (0.50 for ardrone2, 0.60 for ardrone2_h60) and LoE on M1: four-axis hover (the
    exact inverse within [0, 1]) holds up to LoE = 1 - h and not 0.01 beyond; hover with yaw
    given up (wrench_qp: thrust and roll/pitch delivered to 1e-6) holds up to 2 (1 - h) and
    not 0.01 beyond (where that is still a LoE below 1)."""
    vehicle = load_vehicle(name)
    h = vehicle.hover_command
    hover = (vehicle.mass * GRAVITY, 0.0, 0.0, 0.0)

    def allocator(loe, give_up_yaw=False):
        return MotorAllocator(vehicle, (1.0 - loe, 1.0, 1.0, 1.0), give_up_yaw=give_up_yaw)

    def spinning_hover_holds(loe):
        spinning = allocator(loe, give_up_yaw=True)
        delivered = spinning.matrix * vehicle.max_rotor_thrust @ np.array(
            spinning.allocate(hover, 'wrench_qp').command)
        return bool(np.allclose(delivered[:3], hover[:3], atol=1e-6))

    assert max(allocator(1.0 - h - 0.005).wanted_commands(hover)) <= 1.0
    assert max(allocator(1.0 - h + 0.01).wanted_commands(hover)) > 1.0
    assert spinning_hover_holds(2 * (1.0 - h) - 0.005)
    if 2 * (1.0 - h) + 0.01 <= 1.0:  # (for h = 0.50 the edge is a lost rotor)
        assert not spinning_hover_holds(2 * (1.0 - h) + 0.01)


# ------------------------------------------------------------------ wrench_qp vs lsq_linear
@pytest.mark.parametrize('effectiveness, give_up_yaw', [
    ((1.0, 1.0, 1.0, 1.0), False), ((1.0, 1.0, 1.0, 1.0), True),
    ((0.6, 1.0, 0.8, 1.0), False), ((0.6, 1.0, 0.8, 1.0), True),
    ((0.0, 1.0, 1.0, 1.0), True),  # a lost rotor is flown with yaw given up
])
def test_wrench_qp_matches_bounded_least_squares(effectiveness, give_up_yaw):
    """Given 150 random wrenches (many infeasible), nominal, degraded and one rotor lost,
    When wrench_qp allocates them (warm start on: most calls reuse the last active set),
    Then the command matches scipy.optimize.lsq_linear (method bvls) on the same weighted,
    regularized least-squares problem built here from the vehicle matrix, to 1e-6."""
    allocator = MotorAllocator(VEHICLE, effectiveness, give_up_yaw=give_up_yaw)
    H = command_matrix(effectiveness)
    weights = np.array(DEFAULT_WRENCH_WEIGHTS)
    if give_up_yaw:
        weights[3] = 0.0
    target = weights * normalization()
    root_mu = np.sqrt(DEFAULT_REGULARIZATION)
    A = np.vstack((target[:, None] * H, root_mu * np.eye(4)))
    paths = set()
    for wrench in random_wrenches(5, 150, effectiveness=effectiveness):
        wanted = np.linalg.pinv(H) @ wrench
        b = np.concatenate((target * wrench, root_mu * wanted))
        reference = lsq_linear(A, b, bounds=(0.0, 1.0), method='bvls', tol=1e-14).x
        allocation = allocator.allocate(wrench, 'wrench_qp')
        assert allocation.command == pytest.approx(reference, abs=1e-6)
        paths.add(allocation.path)
    assert {'warm_start', 'solver'} <= paths


# ------------------------------------------------------------------ thesis_qp vs brute force
def thesis_problem(wrench, effectiveness=(1.0, 1.0, 1.0, 1.0), weights=DEFAULT_THESIS_WEIGHTS,
                   epsilon=DEFAULT_EPSILON):
    """(5.16)-(5.22) with the ERRATA fixes, written out independently: the cost of delta and
    the motor commands it gives, from the vehicle matrix."""
    inverse = np.linalg.inv(command_matrix(effectiveness))
    hover = np.array([WEIGHT, 0.0, 0.0, 0.0])
    deviation = np.asarray(wrench) - hover
    du = normalization() * deviation
    Q = np.asarray(weights)

    def cost(delta):  # delta: (..., 4)
        return (np.sum(Q * (du - delta * du) ** 2, axis=-1)
                + epsilon * np.sum((1.0 - delta) ** 2, axis=-1))

    def motors(delta):  # M_i = u_R0*_i + H^-1 (delta * (u_R - u_R0))
        return (hover + delta * deviation) @ inverse.T

    return cost, motors, du, inverse, deviation


def test_thesis_qp_is_no_worse_than_a_fine_grid_over_delta():
    """Given 12 seeded random saturating wrenches,
    When thesis_qp allocates them,
    Then its delta is feasible (every motor in [0, 1] to 1e-9, delta in [0, 1]) and its cost
    is at most the lowest cost of the feasible points of a 21^4 grid over [0, 1]^4 (+1e-12),
    and at most the cost of scipy's SLSQP started from that best grid point (+1e-9)."""
    grid = np.array(list(itertools.product(np.linspace(0.0, 1.0, 21), repeat=4)))
    allocator = MotorAllocator(VEHICLE)
    checked = 0
    for wrench in random_wrenches(6, 40, -0.3, 1.3):
        allocation = allocator.allocate(wrench, 'thesis_qp')
        if allocation.path == 'shortcut':
            continue
        cost, motors, _, _, _ = thesis_problem(wrench)
        delta = np.array(allocation.scale)
        assert delta.min() >= 0.0 and delta.max() <= 1.0
        assert motors(delta) == pytest.approx(allocation.command, abs=1e-9)
        m = motors(grid)
        feasible = grid[np.all((m >= 0.0) & (m <= 1.0), axis=1)]
        assert len(feasible) > 0
        costs = cost(feasible)
        assert cost(delta) <= costs.min() + 1e-12
        refined = minimize(cost, feasible[np.argmin(costs)], method='SLSQP',
                           bounds=[(0.0, 1.0)] * 4, options={'ftol': 1e-15, 'maxiter': 500},
                           constraints=[{'type': 'ineq', 'fun': lambda d: 1.0 - motors(d)},
                                        {'type': 'ineq', 'fun': motors}])
        assert motors(refined.x).min() >= -1e-7 and motors(refined.x).max() <= 1 + 1e-7
        assert cost(delta) <= cost(refined.x) + 1e-9
        checked += 1
        if checked == 12:
            break
    assert checked == 12


@pytest.mark.parametrize('give_up_yaw', [False, True])
def test_thesis_qp_satisfies_the_kkt_conditions(give_up_yaw):
    """Given 150 seeded random saturating wrenches,
    When thesis_qp allocates them,
    Then the KKT conditions of the independently written problem hold: feasibility, and
    gradient of the cost = -sum lambda_i grad g_i with lambda >= 0 on the active constraints
    (found by non-negative least squares, residual < 1e-7 of the gradient + 1e-8, the size of
    the epsilon terms; the reported delta is clipped to [0, 1], which moves it by ~1e-8)."""
    allocator = MotorAllocator(VEHICLE, give_up_yaw=give_up_yaw)
    weights = np.array(DEFAULT_THESIS_WEIGHTS)
    checked = 0
    for wrench in random_wrenches(7, 150, -0.4, 1.4):
        allocation = allocator.allocate(wrench, 'thesis_qp')
        if allocation.path == 'shortcut':
            continue
        command = np.array(allocation.command)
        _, _, du, inverse, deviation = thesis_problem(wrench, weights=weights)
        if give_up_yaw:  # variables: delta_1..3 and the delivered yaw torque t (normalized)
            yaw = normalization()[3]
            x = np.array([*allocation.scale[:3], 0.0])
            delivered = np.array([WEIGHT, 0.0, 0.0, 0.0]) + np.append(x[:3] * deviation[:3], 0)
            x[3] = (np.linalg.solve(inverse, command)[3]) * yaw
            gradient = np.append(2 * weights[:3] * du[:3] ** 2 * (x[:3] - 1), 0.0)
            gradient += 2 * DEFAULT_EPSILON * (x - np.append(np.ones(3), du[3]))
            jacobian = np.column_stack((inverse[:, :3] * deviation[:3], inverse[:, 3] / yaw))
            assert np.linalg.solve(inverse, command)[:3] == pytest.approx(delivered[:3],
                                                                          abs=1e-9)
            box = np.zeros((6, 4))
            box[:3, :3], box[3:, :3] = np.eye(3), -np.eye(3)
            box_h = np.concatenate((np.ones(3), np.zeros(3)))
        else:
            x = np.array(allocation.scale)
            gradient = 2 * weights * du ** 2 * (x - 1) + 2 * DEFAULT_EPSILON * (x - 1)
            jacobian = inverse * deviation            # d M / d delta
            box = np.vstack((np.eye(4), -np.eye(4)))
            box_h = np.concatenate((np.ones(4), np.zeros(4)))
        G = np.vstack((jacobian, -jacobian, box))
        g = np.concatenate((command - 1.0, -command, box @ x - box_h))  # g(x) <= 0
        assert g.max() <= 1e-9
        active = g >= -1e-7
        if not active.any():
            assert np.abs(gradient).max() <= 1e-9
        else:
            multipliers, residual = nnls(G[active].T, -gradient)
            assert residual <= 1e-7 * np.abs(gradient).max() + 1e-8
        checked += 1
    assert checked >= 60


def test_thesis_qp_scales_the_thrust_deviation_not_the_weight_compensation():
    """Given a wrench asking for much more thrust than hover plus a yaw torque that cannot all
    be had, when thesis_qp allocates it, then the thrust delivered stays between the hover
    thrust and the request (delta_1 scales only the deviation from m g) and the delivered
    wrench is u_R0 + diag(delta)(u_R - u_R0)."""
    allocator = MotorAllocator(VEHICLE)
    wrench = np.array([1.8 * WEIGHT, 0.01, 0.0, 0.04])
    allocation = allocator.allocate(wrench, 'thesis_qp')
    delta = np.array(allocation.scale)
    hover = np.array([WEIGHT, 0.0, 0.0, 0.0])
    assert np.array(allocation.wrench) == pytest.approx(hover + delta * (wrench - hover),
                                                        abs=1e-9)
    assert WEIGHT < allocation.wrench[0] < wrench[0]
    assert delta[3] < 1.0 - 1e-3


def test_tie_roll_pitch_keeps_the_torque_direction():
    """Given a roll/pitch torque request that saturates the motors (ERRATA (5.22): separate
    delta_2, delta_3 rotate the torque),
    When thesis_qp allocates it as printed and with tie_roll_pitch,
    Then as printed the delivered tau_y/tau_x ratio differs from the request's by more than
    10 % (the torque turns by about 11 degrees), and tied it equals it to 1e-9 with
    delta_2 = delta_3."""
    wrench = np.array([WEIGHT, 0.6, 0.2, 0.0])
    printed = MotorAllocator(VEHICLE).allocate(wrench, 'thesis_qp')
    tied = MotorAllocator(VEHICLE, tie_roll_pitch=True).allocate(wrench, 'thesis_qp')
    ratio = wrench[2] / wrench[1]
    assert abs(printed.wrench[2] / printed.wrench[1] - ratio) > 0.1 * ratio
    assert tied.wrench[2] / tied.wrench[1] == pytest.approx(ratio, abs=1e-9)
    assert tied.scale[1] == pytest.approx(tied.scale[2], abs=1e-12)
    assert tied.scale[1] < 1.0


def test_thesis_matrix_form_is_half_the_cost_to_go():
    """Given the cost-to-go (5.19)/(5.20) and its matrix form with Q = diag(Q_i u_i^2),
    c = -Q_i u_i^2 as printed,
    When both are evaluated on random delta,
    Then 1/2 delta'Q delta + c'delta = (f_o - sum Q_i u_i^2) / 2: the printed matrix form is half
    of f_o (same minimizer, so harmless, but not the equality the thesis writes)."""
    rng = np.random.default_rng(8)
    for _ in range(20):
        u, q, delta = rng.normal(size=4), rng.uniform(0.1, 2, 4), rng.uniform(0, 1, 4)
        f_o = np.sum(q * (u - delta * u) ** 2)
        matrix_form = 0.5 * delta @ np.diag(q * u ** 2) @ delta - (q * u ** 2) @ delta
        assert matrix_form == pytest.approx((f_o - np.sum(q * u ** 2)) / 2, rel=1e-12)


# ------------------------------------------------------------------ faults and errors
@pytest.mark.parametrize('mode', MODES)
def test_loss_of_effectiveness_uses_the_degraded_matrix(mode):
    """Given LoE 40 % on M1 and a feasible wrench, when every mode allocates it, then the
    command produces the wrench through the degraded matrix (to 1e-9), the command differs
    from the nominal allocation (M1 asked for more), and degraded() gives the same."""
    effectiveness = (0.6, 1.0, 1.0, 1.0)
    allocator = MotorAllocator(VEHICLE, effectiveness)
    wrench = command_matrix(effectiveness) @ np.array([0.7, 0.4, 0.5, 0.45])
    allocation = allocator.allocate(wrench, mode)
    assert command_matrix(effectiveness) @ np.array(allocation.command) == pytest.approx(
        wrench, abs=1e-9)
    assert allocation.wrench == pytest.approx(wrench, abs=1e-9)
    nominal = MotorAllocator(VEHICLE).allocate(wrench, mode)
    assert allocation.command[0] > nominal.command[0] + 0.1
    degraded = MotorAllocator(VEHICLE).degraded(effectiveness, give_up_yaw=False)
    assert degraded.allocate(wrench, mode).command == pytest.approx(allocation.command,
                                                                    abs=1e-12)


@pytest.mark.parametrize('mode', MODES)
@pytest.mark.parametrize('bad', [float('nan'), float('inf'), -float('inf')])
def test_non_finite_wrench_raises_allocation_error(mode, bad):
    """Given a wrench with a NaN or infinite component, when any mode allocates it, then
    AllocationError is raised (never a NaN command)."""
    allocator = MotorAllocator(VEHICLE)
    for axis in range(4):
        wrench = [WEIGHT, 0.0, 0.0, 0.0]
        wrench[axis] = bad
        with pytest.raises(AllocationError, match='finite'):
            allocator.allocate(wrench, mode)


def test_infeasible_thesis_qp_raises_allocation_error():
    """Given LoE 60 % on M1 without giving up yaw, the hover wrench cannot be produced and
    thesis_qp's delta = 0 (hover) is infeasible: when thesis_qp allocates hover, then
    AllocationError is raised; wrench_qp (always feasible) still returns bounded commands."""
    allocator = MotorAllocator(VEHICLE, (0.4, 1.0, 1.0, 1.0))
    with pytest.raises(AllocationError, match='piqp'):
        allocator.allocate((WEIGHT, 0.0, 0.0, 0.0), 'thesis_qp')
    command = np.array(allocator.allocate((WEIGHT, 0.0, 0.0, 0.0), 'wrench_qp').command)
    assert command.min() >= 0.0 and command.max() <= 1.0


def test_thesis_qp_with_a_lost_rotor_raises_and_wrench_qp_copes():
    """Given a rotor fully lost (effectiveness 0: the matrix is singular), when thesis_qp
    allocates, then AllocationError says to use wrench_qp; wrench_qp with yaw given up keeps
    thrust and roll/pitch of a feasible request to 1e-6."""
    effectiveness = (0.0, 1.0, 1.0, 1.0)
    allocator = MotorAllocator(VEHICLE, effectiveness, give_up_yaw=True)
    with pytest.raises(AllocationError, match='wrench_qp'):
        allocator.allocate((WEIGHT, 0.0, 0.0, 0.0), 'thesis_qp')
    wrench = command_matrix(effectiveness) @ np.array([0.3, 0.9, 0.6, 0.9])
    allocation = allocator.allocate(wrench[:3].tolist() + [0.0], 'wrench_qp')
    assert np.array(allocation.wrench[:3]) == pytest.approx(wrench[:3], abs=1e-6)


def test_bad_arguments_raise_value_error():
    """Given an unknown mode or rotor effectiveness outside [0, 1], then ValueError."""
    with pytest.raises(ValueError, match='modes'):
        MotorAllocator(VEHICLE).allocate((WEIGHT, 0, 0, 0), 'quadprog')
    with pytest.raises(ValueError, match='rotor_effectiveness'):
        MotorAllocator(VEHICLE, (1.2, 1.0, 1.0, 1.0))
    with pytest.raises(ValueError, match='rotor_effectiveness'):
        MotorAllocator(VEHICLE, (1.0, 1.0, 1.0))


def test_the_solver_is_imported_only_when_a_qp_needs_it():
    """Importing the allocation (the run's parameter check, a clip allocator) does not import
    qpsolvers and scipy, 0.4-0.5 s of a process's start; the first solve does."""
    import subprocess
    import sys
    script = ('import sys; from qt_common.vehicle import load_vehicle; '
              'from qt_control.allocation import MotorAllocator; '
              'allocator = MotorAllocator(load_vehicle("ardrone2"), shortcut=False, '
              'warm_start=False); '
              'allocator.allocate([20.0, 0.0, 0.0, 0.0], "clip"); '
              'print("qpsolvers" in sys.modules, "scipy" in sys.modules, end=" "); '
              'allocator.allocate([30.0, 2.0, 0.0, 0.0], "thesis_qp"); '
              'print("qpsolvers" in sys.modules, end="")')
    result = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                            check=True)
    assert result.stdout == 'False False True', result.stdout

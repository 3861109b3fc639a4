"""Motor allocation: from the wrench u_R = [u1, tau_x, tau_y, tau_z] to rotor commands.

Pure core (no ROS). One matrix: ``H_n = effectiveness_matrix(vehicle, rotor_effectiveness) *
f_max`` maps the normalized rotor commands c (f_i / f_max, motor bounds 0 <= c_i <= 1) to the
wrench (N, N m); it is H^T of (5.2)/(5.13) (:func:`qt_common.vehicle.effectiveness_matrix`).
Its inverse (a pseudo-inverse if a rotor is fully lost) gives the *wanted* commands.

Modes (:data:`MODES`):

``inverse``
    The exact inverse, unbounded: ``Allocation.command`` is the wanted command as it is, and may
    lie outside [0, 1] (``Allocation.bounded`` is False). It shows the saturation problem; the
    caller must still bound what goes to the motors (and flag it).
``clip``
    The exact inverse, then each command clipped to [0, 1]: the usual naive baseline, which
    changes the thrust and torques it delivers whenever a motor saturates.
``thesis_qp``
    The thesis's bounded architecture (5.16)-(5.22) with the fixes of ERRATA Chapter 5:

    * (5.16) u_R* = u_R0 + diag(delta) (u_R - u_R0), delta in [0, 1]^4 (one scale factor per
      wrench component; "delta_M^T u_R" is a typo). u_R0 = [m g, 0, 0, 0] is the hover wrench
      and u_R0* = H^-1 u_R0 the per-motor hover command: the thesis's b of (5.22) subtracts
      u_R0* per motor (with loss of effectiveness the rotors' hover commands differ),
      which is right only if the scaled u_R1 is the thrust *deviation* from
      hover (ERRATA (5.21)/(5.22), first reading). We take that reading: it keeps the printed
      b (with u_R0* made per motor), never scales the weight compensation away (delta = 0 means
      "hover thrust, no correction", not "motors off"), and it is the reading in which the
      ERRATA's singular-Q remark bites (u_R1 - u_R0 = 0 at hover). The controller's effort
      carries the *total* thrust, so the allocator subtracts u_R0 itself; the other reading
      (b = [sigma_max; -sigma_min] with u_R1 the total thrust) would let the QP trade the
      weight compensation for torque.
    * (5.19)/(5.20) cost sum_i Q_i (du_i - delta_i du_i)^2 on the normalized deviation
      du = D (u_R - u_R0), D = the per-motor command per unit of each wrench component of
      the nominal vehicle (so that H^-1 diag(1/D) has the +-1 entries of the thesis's H). The
      thesis's Q = diag(Q_i du_i^2) is singular when some du_i = 0: we add
      epsilon * sum_i (1 - delta_i)^2, i.e. epsilon I on Q *and* -epsilon on c, which keeps
      delta = 1 the unconstrained optimum (adding epsilon I to Q alone would bias every delta
      below 1). Weights ``thesis_weights`` Q_i, default :data:`DEFAULT_THESIS_WEIGHTS`
      = (1, 1, 1, 1e-6): the thesis gives no values; (5.19) is a weighted sum of squared
      residuals (du_i - du_i*)^2, so Q_i = W_i^2 gives the priority of ``wrench_qp``.
    * (5.18)/(5.22) A_M = [Hm diag(du); -Hm diag(du)], b = [1 - u_R0*; u_R0*] with Hm =
      H^-1 diag(1/D) (ERRATA: the |.| of (5.21) contradicts (5.22); (5.22) is the one meant:
      sigma_min <= M_i <= sigma_max, here 0 and 1), plus the bounds 0 <= delta <= 1.
    * ``tie_roll_pitch=True`` uses one common delta for roll and pitch (ERRATA: separate
      delta_2, delta_3 rotate the roll/pitch torque direction); default False, as printed.
``wrench_qp``
    Weighted least-squares tracking of the wrench under the motor bounds:
    min_c ||W D (H_n c - u)||^2 + mu ||c - c_wanted||^2, 0 <= c <= 1, W =
    diag(``wrench_weights``) on the normalized residual (default
    :data:`DEFAULT_WRENCH_WEIGHTS` = 1, 1, 1, 1e-3: thrust and roll/pitch well before yaw,
    squared weights 1 : 1e-6; with 0.01 a saturated yaw request still leaks about 1.4e-4 of
    the motor range into roll, 0.7 % of a 0.02 N m roll request, with 1e-3 about 1e-6),
    mu = ``regularization`` (1e-8) toward the wanted commands, so the problem stays strictly
    convex with yaw given up and the optimum is the wanted command whenever that is feasible.

Both QP modes are solved with ``qpsolvers.solve_qp(..., solver='piqp')``. qpsolvers' piqp
interface ignores ``initvals`` (piqp is an interior-point method without primal warm start),
so the warm start is done here, and is exact: (1) if the wanted command is within bounds it is
the optimum and is returned without the solver (``path='shortcut'``); (2) otherwise a few
active-set steps start from the active set of the previous solution (at 500 Hz it rarely
changes): each solves the KKT system of the set, and primal feasibility with non-negative
multipliers certifies the optimum of this convex QP (``path='warm_start'``); (3) only if that
fails within :data:`_WARM_START_STEPS` steps is piqp called (``path='solver'``), and its
solution is polished by the same certified active-set steps from the rows it ends up at (an
interior point stops short of the bounds, visibly so when the cost is flat: only yaw, or only
epsilon terms, left to trade); ``path='solver_unpolished'`` marks the rare piqp solution
that could not be certified (still bounds-checked).

Every mode except ``inverse`` returns commands within [0, 1] exactly and finite: a solver
result outside the bounds by more than :data:`BOUND_TOLERANCE` raises; the tiny rest is
clipped. A non-finite wrench, a solver failure or an infeasible problem raises
:class:`AllocationError` (the node turns it into its safe command).

Faults: construct with ``rotor_effectiveness`` = 1 - LoE (the estimated effectiveness) and
``give_up_yaw=True`` for the emergency allocation: in ``wrench_qp`` the yaw weight is 0, in
``thesis_qp`` the delivered yaw torque is a free variable (cost epsilon toward the wanted one)
and its scale factor is reported as 0. ``inverse`` and ``clip`` ignore ``give_up_yaw``.
:meth:`MotorAllocator.degraded` builds such an allocator with the same settings.

All constant matrices are built at construction; a call does a few 4 x 4 products. An
allocator keeps its warm-start state and a scratch matrix: use one per thread.
"""
from collections import namedtuple
import functools
import math

import numpy as np

from qt_common.conventions import GRAVITY
from qt_common.vehicle import effectiveness_matrix

MODES = ('inverse', 'clip', 'thesis_qp', 'wrench_qp')
BOUNDED_MODES = ('clip', 'thesis_qp', 'wrench_qp')  # modes whose command is within [0, 1]
QP_MODES = ('thesis_qp', 'wrench_qp')  # modes that may call the solver
DEFAULT_WRENCH_WEIGHTS = (1.0, 1.0, 1.0, 1e-3)  # W of wrench_qp, on the normalized residual
DEFAULT_THESIS_WEIGHTS = tuple(w * w for w in DEFAULT_WRENCH_WEIGHTS)  # Q_i of (5.19) = W_i^2
DEFAULT_EPSILON = 1e-8         # thesis_qp: epsilon of the epsilon I added to Q
DEFAULT_REGULARIZATION = 1e-8  # wrench_qp: mu, weight toward the wanted commands
BOUND_TOLERANCE = 1e-6         # largest solver violation of a motor bound that is clipped
_KKT_TOLERANCE = 1e-9          # feasibility / multiplier sign tolerance of the exact KKT check
_PIQP_OPTIONS = {'eps_abs': 1e-9, 'eps_rel': 1e-10}
_WARM_START_STEPS = 3          # active-set steps tried from the previous active set
_POLISH_STEPS = 12             # active-set steps polishing piqp's solution

Allocation = namedtuple('Allocation', [
    'command',    # [1] per-rotor normalized thrust; within [0, 1] unless `bounded` is False
    'saturated',  # per rotor: the wanted command was outside [0, 1]
    'wanted',     # [1] the unbounded commands of the exact inverse
    'scale',      # [1] thesis_qp's delta (thrust deviation, roll, pitch, yaw); ones otherwise
    'wrench',     # (N, N m) the wrench the command produces: u_R* (feed it to the observer)
    'bounded',    # False only for `inverse`: `command` is then the unbounded value
    'path',       # 'direct' (inverse, clip), 'shortcut', 'warm_start', 'solver' (piqp,
                  # polished to the certified optimum) or 'solver_unpolished' (piqp as is)
])


@functools.cache
def qp_solver():
    """The qpsolvers module, imported on first use: with scipy it costs 0.4-0.5 s of a
    process's start, which inverse and clip never need. The allocator node of a QP mode calls
    it at start, so that no real-time step waits for the import."""
    import qpsolvers
    return qpsolvers


class AllocationError(RuntimeError):
    """The wrench could not be allocated (non-finite input, solver failure, infeasible)."""


_NONE_ACTIVE = np.zeros(0, dtype=int)


def _kkt_point(P, q, G, h, active):
    """x and multipliers of min 1/2 x'Px + q'x s.t. G_A x = h_A (A = ``active``), or None.

    Linearly dependent active rows (two motors that saturate together in a symmetric case)
    make the KKT matrix singular: then the minimum-norm least-squares solution is used (its
    multipliers share the load) and its residual is checked.
    """
    n, k = q.shape[0], len(active)
    if k == 0:
        try:
            return np.linalg.solve(P, -q), np.zeros(0)
        except np.linalg.LinAlgError:
            return None
    rows = G[active]
    kkt = np.zeros((n + k, n + k))
    kkt[:n, :n] = P
    kkt[:n, n:] = rows.T
    kkt[n:, :n] = rows
    rhs = np.concatenate((-q, h[active]))
    solution = None
    if k <= n:
        try:
            solution = np.linalg.solve(kkt, rhs)
        except np.linalg.LinAlgError:
            pass
        # a nearly singular system solves "fine" with huge opposite multipliers: redo it
        if solution is not None and np.abs(solution[n:]).max() > 1e6 * (1.0 + np.abs(q).max()):
            solution = None
    if solution is None:
        solution = np.linalg.lstsq(kkt, rhs, rcond=1e-12)[0]
        if np.abs(kkt @ solution - rhs).max() > _KKT_TOLERANCE * (1.0 + np.abs(rhs).max()):
            return None
    if not np.all(np.isfinite(solution)):
        return None
    return solution[:n], solution[n:]


def _active_set(P, q, G, h, active, iterations):
    """The minimizer of 1/2 x'Px + q'x s.t. Gx <= h, certified by its KKT conditions, found by
    at most ``iterations`` active-set steps from the guess ``active``; else (None, guess).

    Each step solves the KKT system of the current set; a violated row is added (the most
    violated), else a row with a negative multiplier is dropped (the most negative). Primal
    feasibility and non-negative multipliers certify the global optimum of this convex QP.
    """
    active = list(int(i) for i in active)
    dual_floor = -_KKT_TOLERANCE * (1.0 + np.abs(q).max())
    for _ in range(iterations):
        point = _kkt_point(P, q, G, h, active)
        if point is None:
            return None, active
        x, multipliers = point
        violation = G @ x - h
        worst = int(np.argmax(violation))
        if violation[worst] > _KKT_TOLERANCE:
            if worst in active:
                return None, active
            active.append(worst)
        elif multipliers.size and multipliers.min() < dual_floor:
            del active[int(np.argmin(multipliers))]
        else:
            return x, active
    return None, active


class MotorAllocator:
    """Allocates wrenches to the four rotors of ``vehicle`` (see the module doc for the modes).

    ``rotor_effectiveness``: 1 - LoE per rotor, each in [0, 1]. ``give_up_yaw``: the QP modes
    leave the yaw torque free (emergency). ``thesis_weights`` (Q_i), ``epsilon``,
    ``tie_roll_pitch``: thesis_qp. ``wrench_weights``, ``regularization``: wrench_qp.
    ``hover_thrust`` [N]: u_R0 of thesis_qp (default m g). ``shortcut``, ``warm_start``: the
    exact ways around the solver (switch off only to test the solver path).
    """

    def __init__(self, vehicle, rotor_effectiveness=(1.0, 1.0, 1.0, 1.0), give_up_yaw=False,
                 thesis_weights=DEFAULT_THESIS_WEIGHTS, wrench_weights=DEFAULT_WRENCH_WEIGHTS,
                 epsilon=DEFAULT_EPSILON, regularization=DEFAULT_REGULARIZATION,
                 tie_roll_pitch=False, hover_thrust=None, shortcut=True, warm_start=True):
        effectiveness = tuple(float(e) for e in rotor_effectiveness)
        if len(effectiveness) != 4 or not all(0.0 <= e <= 1.0 for e in effectiveness):
            raise ValueError(f'rotor_effectiveness needs four values in [0, 1], got '
                             f'{rotor_effectiveness!r}')
        for name, values in (('thesis_weights', thesis_weights),
                             ('wrench_weights', wrench_weights)):
            if len(values) != 4 or not all(math.isfinite(v) and v >= 0 for v in values):
                raise ValueError(f'{name} needs four finite values >= 0, got {values!r}')
        for name, value in (('epsilon', epsilon), ('regularization', regularization)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a finite number > 0, got {value!r}')
        self._settings = dict(thesis_weights=tuple(thesis_weights),
                              wrench_weights=tuple(wrench_weights), epsilon=epsilon,
                              regularization=regularization, tie_roll_pitch=tie_roll_pitch,
                              hover_thrust=hover_thrust, shortcut=shortcut,
                              warm_start=warm_start)
        self.vehicle = vehicle
        self.rotor_effectiveness = effectiveness
        self.give_up_yaw = bool(give_up_yaw)
        self.shortcut = bool(shortcut)
        self.warm_start = bool(warm_start)
        self.max_thrust = vehicle.max_rotor_thrust
        self.matrix = effectiveness_matrix(vehicle, effectiveness)  # f [N] -> wrench
        self.invertible = bool(np.linalg.cond(self.matrix) < 1e10)
        self.inverse = (np.linalg.inv(self.matrix) if self.invertible
                        else np.linalg.pinv(self.matrix))          # wrench -> f [N]
        self.command_matrix = self.matrix * self.max_thrust          # H_n: c -> wrench
        self.command_inverse = self.inverse / self.max_thrust        # wrench -> wanted c
        # D: per-motor command per unit of each wrench component, nominal vehicle.
        nominal = np.linalg.inv(effectiveness_matrix(vehicle)) / self.max_thrust
        self.normalization = np.abs(nominal).mean(axis=0)
        self._build_thesis_qp(np.asarray(thesis_weights, dtype=float), epsilon, tie_roll_pitch,
                              vehicle.mass * GRAVITY if hover_thrust is None else hover_thrust)
        self._build_wrench_qp(np.asarray(wrench_weights, dtype=float), regularization)
        self._active = {'thesis_qp': _NONE_ACTIVE, 'wrench_qp': _NONE_ACTIVE}

    def degraded(self, rotor_effectiveness, give_up_yaw=True):
        """An allocator with the same settings for the rotor effectiveness 1 - LoE."""
        return MotorAllocator(self.vehicle, rotor_effectiveness, give_up_yaw, **self._settings)

    # -- construction ----------------------------------------------------------------------
    def _build_thesis_qp(self, weights, epsilon, tie_roll_pitch, hover_thrust):
        self.hover_wrench = np.array([float(hover_thrust), 0.0, 0.0, 0.0])
        self.hover_commands = self.command_inverse @ self.hover_wrench  # u_R0*, per motor
        # Hm: normalized wrench -> commands (the thesis's H, +-1 entries when nominal).
        hm = self.command_inverse / self.normalization
        self._thesis_motor_rows = np.vstack((hm, -hm))
        # Variables x: the scale factors delta (roll and pitch tied if asked), then the free
        # normalized yaw torque if yaw is given up. delta = T x.
        if tie_roll_pitch:
            columns = [[1, 0, 0, 0], [0, 1, 1, 0], [0, 0, 0, 1]]
        else:
            columns = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
        self._thesis_map = np.array(columns, dtype=float).T      # 4 x n
        n = self._thesis_map.shape[1]
        scaled = n - 1 if self.give_up_yaw else n                # variables bounded to [0, 1]
        self._thesis_weights = weights.copy()
        if self.give_up_yaw:
            self._thesis_weights[3] = 0.0
        self._thesis_epsilon = epsilon
        box = np.zeros((2 * scaled, n))                          # delta <= 1, -delta <= 0
        box[:scaled, :scaled] = np.eye(scaled)
        box[scaled:, :scaled] = -np.eye(scaled)
        self._thesis_h = np.concatenate((1.0 - self.hover_commands, self.hover_commands,
                                         np.ones(scaled), np.zeros(scaled)))
        self._thesis_G = np.zeros((8 + 2 * scaled, n))
        self._thesis_G[8:] = box
        self._thesis_reference = np.ones(n)
        self._thesis_scaled = scaled
        self._thesis_eye = epsilon * np.eye(n)

    def _build_wrench_qp(self, weights, regularization):
        if self.give_up_yaw:
            weights = weights.copy()
            weights[3] = 0.0
        target = weights * self.normalization                    # W D
        A = target[:, None] * self.command_matrix                # W D H_n
        self._wrench_P = 2.0 * (A.T @ A + regularization * np.eye(4))
        self._wrench_Lq = -2.0 * (A.T * target + regularization * self.command_inverse)
        self._wrench_free = np.linalg.solve(self._wrench_P, -self._wrench_Lq)  # u -> c_free
        self._wrench_G = np.vstack((np.eye(4), -np.eye(4)))
        self._wrench_h = np.concatenate((np.ones(4), np.zeros(4)))

    # -- allocation ------------------------------------------------------------------------
    def wanted_commands(self, wrench):
        """Normalized commands that produce ``wrench`` exactly, ignoring the motor bounds."""
        return self.command_inverse @ np.asarray(wrench, dtype=float)

    def allocate(self, wrench, mode='clip'):
        """Commands for ``wrench`` (total thrust [N], torques [N m]) in ``mode``.

        Raises ValueError for an unknown mode, AllocationError for a wrench that is not four
        finite numbers or a failed solve.
        """
        if mode not in MODES:
            raise ValueError(f'unknown allocation mode {mode!r}; modes: {", ".join(MODES)}')
        try:
            u = np.array(wrench, dtype=float)
        except (TypeError, ValueError) as error:
            raise AllocationError(f'the wrench must be four finite numbers, got {wrench!r}') \
                from error
        if u.shape != (4,) or not all(map(math.isfinite, u.tolist())):
            raise AllocationError(f'the wrench must be four finite numbers, got {wrench!r}')
        wanted = self.command_inverse @ u
        wanted_list = wanted.tolist()
        inside = min(wanted_list) >= 0.0 and max(wanted_list) <= 1.0
        scale = (1.0, 1.0, 1.0, 1.0)
        path = 'direct'
        if mode == 'inverse':
            command = wanted_list
        elif mode == 'clip':
            command = [0.0 if w < 0.0 else 1.0 if w > 1.0 else w for w in wanted_list]
        elif mode == 'thesis_qp':
            command, delta, path = self._thesis_qp(u, wanted, inside)
            scale = tuple(delta)
            command = self._bounded(command, mode)
        else:
            command, path = self._wrench_qp(u, wanted, inside)
            command = self._bounded(command, mode)
        delivered = (self.command_matrix @ np.array(command)).tolist()
        return Allocation(tuple(command), tuple(w < 0.0 or w > 1.0 for w in wanted_list),
                          tuple(wanted_list), scale, tuple(delivered), mode != 'inverse', path)

    @staticmethod
    def _bounded(command, mode):
        """``command`` (an array) as a list within [0, 1]; AllocationError if it is not finite
        or leaves the bounds by more than BOUND_TOLERANCE."""
        values = command.tolist()
        if not all(map(math.isfinite, values)):
            raise AllocationError(f'{mode}: non-finite motor command {values}')
        violation = max(-min(values), max(values) - 1.0)
        if violation > BOUND_TOLERANCE:
            raise AllocationError(f'{mode}: the solution leaves the motor bounds by '
                                  f'{violation:.3g} > {BOUND_TOLERANCE:g}')
        return [0.0 if c < 0.0 else 1.0 if c > 1.0 else c for c in values]

    def _solve(self, mode, P, q, G, h):
        """Exact warm start from the previous active set, else piqp (polished)."""
        if self.warm_start:
            x, active = _active_set(P, q, G, h, self._active[mode], _WARM_START_STEPS)
            if x is not None:
                self._active[mode] = np.array(active, dtype=int)
                return x, 'warm_start'
        scale = 1.0 / max(np.abs(P).max(), np.abs(q).max(), 1e-300)  # same minimizer
        try:
            x = qp_solver().solve_qp(P * scale, q * scale, G, h, solver='piqp', **_PIQP_OPTIONS)
        except Exception as error:  # noqa: BLE001 - any solver exception is a failed solve
            raise AllocationError(f'{mode}: piqp raised {type(error).__name__}: '
                                  f'{error}') from error
        if x is None or not np.all(np.isfinite(x)):
            raise AllocationError(f'{mode}: piqp found no solution (infeasible or failed) '
                                  f'for P={P.tolist()}, q={q.tolist()}')
        # Polish: the exact, KKT-certified optimum, by active-set steps from the rows piqp's
        # interior point ends up at. On a flat cost (only yaw, or only the epsilon terms, left
        # to trade) piqp may stop visibly inside a bound, so "nearly active" is generous.
        guess = np.flatnonzero(G @ x - h >= -1e-4)
        polished, active = _active_set(P, q, G, h, guess, _POLISH_STEPS)
        if polished is None:
            polished, active = _active_set(P, q, G, h, (), _POLISH_STEPS)
        if polished is None:  # not certified: piqp's own solution (bounds checked later)
            self._active[mode] = guess
            return x, 'solver_unpolished'
        self._active[mode] = np.array(active, dtype=int)
        return polished, 'solver'

    def _thesis_qp(self, u, wanted, inside):
        if not self.invertible:
            raise AllocationError('thesis_qp needs an invertible effectiveness matrix (a rotor '
                                  'is fully lost); use wrench_qp')
        if self.shortcut and inside:
            self._active['thesis_qp'] = _NONE_ACTIVE
            return wanted, [1.0, 1.0, 1.0, 1.0], 'shortcut'
        du = self.normalization * (u - self.hover_wrench)   # normalized deviation from hover
        B = self._thesis_map * du[:, None]                   # delivered deviation = B x
        reference = self._thesis_reference
        if self.give_up_yaw:
            B[3, -1] = 1.0                                   # x[-1] is the yaw torque itself
            reference = reference.copy()
            reference[-1] = du[3]
        weighted = B.T * self._thesis_weights
        P = 2.0 * (weighted @ B + self._thesis_eye)
        q = -2.0 * (weighted @ du + self._thesis_epsilon * reference)
        G = self._thesis_G                                   # box rows prebuilt, motor rows
        np.matmul(self._thesis_motor_rows, B, out=G[:8])     # A_M of (5.22), in place
        x, path = self._solve('thesis_qp', P, q, G, self._thesis_h)
        command = self.hover_commands + G[:4] @ x
        delta = self._thesis_map[:, :self._thesis_scaled] @ x[:self._thesis_scaled]
        if self.give_up_yaw:
            delta[3] = 0.0
        return command, [0.0 if d < 0.0 else 1.0 if d > 1.0 else d for d in delta.tolist()], path

    def _wrench_qp(self, u, wanted, inside):
        if self.shortcut:
            if self.invertible:
                free, feasible = wanted, inside
            else:
                free = self._wrench_free @ u
                feasible = free.min() >= 0.0 and free.max() <= 1.0
            if feasible:
                self._active['wrench_qp'] = _NONE_ACTIVE
                return free, 'shortcut'
        q = self._wrench_Lq @ u
        x, path = self._solve('wrench_qp', self._wrench_P, q, self._wrench_G, self._wrench_h)
        return x, path

"""The allocator's controlled descent core (qt_control/descent.py), on the real plant in-process.

Closed loops: Quadrotor (qt_sim.dynamics) stepped at 1 kHz, the descent at 500 Hz, allocated with
MotorAllocator in each bounded mode (as the allocator node does when the controller is silent).
"""
import math

import numpy as np
import pytest

from qt_common.conventions import GRAVITY, quaternion_from_euler
from qt_common.vehicle import load_vehicle
from qt_control.allocation import MotorAllocator
from qt_control.descent import DescentGains, ImuDescent, descent_wrench, landing_override
from qt_control.descent import sink_rate
from plant_loop import RATE, airborne, hold, state_at, state_of

VEHICLE = load_vehicle('ardrone2')


def descend(mode='clip', position=(0.0, 0.0, 2.0), angles=(0.0, 0.0, 0.0),
            velocity=(0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0), duration=10.0,
            effectiveness=(1.0, 1.0, 1.0, 1.0)):
    """Fly the descent from an airborne state (rotors at hover speed); returns (sim, log).

    log columns: t [s], z [m], vz [m/s], tilt [rad], landed (0/1), min and max command.
    """
    sim = airborne(VEHICLE, position, quaternion=quaternion_from_euler(*angles),
                   velocity=velocity, angular_velocity=rates)
    allocator = MotorAllocator(VEHICLE)
    dt = 1.0 / RATE
    log, landed = [], False
    for k in range(int(round(duration * RATE))):
        result = descent_wrench(state_of(sim, k * dt), VEHICLE)
        landed = landed or result.landed
        if landed:
            command = (0.0,) * 4
        else:
            command = allocator.allocate(result.wrench, mode).command
        assert all(math.isfinite(c) and 0.0 <= c <= 1.0 for c in command), command
        hold(sim, command)
        log.append((k * dt, sim.position[2], sim.velocity[2], result.tilt, float(landed),
                    min(command), max(command)))
        if sim.crashed:
            break
    return sim, np.array(log)


def test_level_still_vehicle_gets_hover_thrust_minus_the_sink_correction():
    """Given the vehicle level and still at 1 m, the wrench has no torque and the thrust asks
    for the sink rate: m (g - k v) below the hover thrust."""
    gains = DescentGains()
    result = descent_wrench(state_at(), VEHICLE, gains)
    assert result.wrench[1:] == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    assert result.wrench[0] == pytest.approx(
        VEHICLE.mass * (GRAVITY - gains.vertical_gain * gains.speed))
    assert result.speed_wanted == -gains.speed and not result.landed


@pytest.mark.parametrize('angles', [(0.3, 0.0, 0.0), (0.0, -0.4, 1.0), (0.5, 0.5, -2.0)])
def test_torque_rotates_a_tilted_vehicle_back_to_level(angles):
    """Given a tilt about any axis (at any heading), the torque points against the tilt:
    roll > 0 gives tau_x < 0, pitch > 0 gives tau_y < 0, and no yaw torque without yaw rate."""
    roll, pitch, _ = angles
    result = descent_wrench(state_at(angles=angles), VEHICLE)
    _, tau_x, tau_y, tau_z = result.wrench
    assert tau_x * roll <= 0.0 and tau_y * pitch <= 0.0
    assert abs(tau_x) + abs(tau_y) > 0.0
    assert tau_z == 0.0
    assert result.tilt == pytest.approx(math.acos(math.cos(roll) * math.cos(pitch)))


def test_rates_are_damped():
    result = descent_wrench(state_at(rates=(1.0, -2.0, 0.5)), VEHICLE)
    assert result.wrench[1] < 0 < result.wrench[2] and result.wrench[3] < 0


def test_flare_slows_the_sink_near_the_ground():
    gains = DescentGains(speed=0.5, touchdown_speed=0.2, flare_height=0.4)
    assert sink_rate(2.0, gains) == 0.5
    assert sink_rate(0.2, gains) == pytest.approx(0.35)
    assert sink_rate(0.0, gains) == pytest.approx(0.2)


def test_landed_only_near_the_ground_and_slow():
    assert descent_wrench(state_at((0, 0, 0.0)), VEHICLE).landed
    assert descent_wrench(state_at((0, 0, 0.02), velocity=(0.3, 0, -0.05)), VEHICLE).landed
    assert not descent_wrench(state_at((0, 0, 0.02), velocity=(0, 0, -0.3)), VEHICLE).landed
    assert not descent_wrench(state_at((0, 0, 0.2)), VEHICLE).landed
    assert descent_wrench(state_at((0, 0, 0.0)), VEHICLE).wrench == (0.0, 0.0, 0.0, 0.0)


def test_non_finite_state_gives_a_finite_level_sink():
    state = state_at()._replace(velocity=(0.0, math.nan, 0.0))
    result = descent_wrench(state, VEHICLE)
    assert all(math.isfinite(v) for v in result.wrench)
    assert result.wrench[1:] == (0.0, 0.0, 0.0) and 0 < result.wrench[0] < VEHICLE.mass * GRAVITY


def test_upside_down_and_extreme_states_stay_finite_and_bounded():
    gains = DescentGains()
    for angles in [(math.pi, 0.0, 0.0), (0.0, math.pi / 2, 0.0), (3.0, 1.0, 2.0)]:
        result = descent_wrench(state_at(angles=angles, rates=(30.0, -30.0, 10.0),
                                         velocity=(5.0, 5.0, -8.0)), VEHICLE, gains)
        assert all(math.isfinite(v) for v in result.wrench)
        assert 0.0 <= result.wrench[0] <= gains.max_thrust_ratio * VEHICLE.mass * GRAVITY


def test_gains_are_checked():
    with pytest.raises(ValueError):
        DescentGains(speed=math.nan)
    with pytest.raises(ValueError):
        DescentGains(min_cos_tilt=0.0)


@pytest.mark.parametrize('mode', ['clip', 'thesis_qp', 'wrench_qp'])
def test_tilted_tumbling_vehicle_levels_then_sinks_at_the_rate_and_lands_softly(mode):
    """Given the vehicle at 2 m, rolled 23 deg and pitched -17 deg, rolling at 1 rad/s, moving
    0.5 m/s sideways and 0.3 m/s up, when the descent flies it, then it is level (tilt < 1 deg)
    within 0.5 s, sinks at 0.5 m/s within 10 % on the way down, touches down below 0.3 m/s
    (crash speed 1.5 m/s), is declared landed and stays on the ground without crashing."""
    sim, log = descend(mode, angles=(0.4, -0.3, 0.5), velocity=(0.5, 0.0, 0.3),
                       rates=(1.0, 0.0, 0.5))
    t, z, vz, tilt, landed = log[:, 0], log[:, 1], log[:, 2], log[:, 3], log[:, 4]
    assert not sim.crashed
    assert tilt[t >= 0.5].max() < math.radians(1.0)
    cruise = (z < 1.5) & (z > 0.6)
    assert cruise.sum() > 0.5 * RATE
    assert vz[cruise] == pytest.approx(-0.5, rel=0.1)
    assert sim.impact_speed < 0.3
    assert landed[-1] == 1.0 and sim.position[2] == 0.0 and sim.on_ground
    first_landed = t[np.flatnonzero(landed)[0]]
    assert 3.5 < first_landed < 6.0   # 2.3 m up, then about 1.6 m at 0.5 m/s and the flare


def test_descends_with_a_rotor_loss_the_allocator_knows():
    """Given 40 % LoE on M1 and an allocator built for it (what the supervisor passes on), the
    descent still lands level and softly."""
    sim = airborne(VEHICLE, (0.0, 0.0, 1.5))
    effectiveness = (0.6, 1.0, 1.0, 1.0)
    sim.rotor_loss_of_effectiveness[0] = 0.4
    allocator = MotorAllocator(VEHICLE).degraded(effectiveness, give_up_yaw=True)
    dt = 1.0 / RATE
    landed = False
    for k in range(int(8 * RATE)):
        result = descent_wrench(state_of(sim, k * dt), VEHICLE)
        landed = landed or result.landed
        hold(sim, (0.0,) * 4 if landed else allocator.allocate(result.wrench, 'wrench_qp').command)
    assert landed and not sim.crashed and sim.impact_speed < 0.3


def test_landing_override_sinks_at_the_descent_rate_with_the_flare_and_stops_on_the_ground():
    """Given the landing a controller flies once its reference is lost, the set-point holds
    the start's x, y at the measured height; it sinks at the speed above the flare, slower
    within it (0.2 m/s at the ground), and stops the motors once down and slow."""
    gains = DescentGains(speed=0.5, touchdown_speed=0.2)
    high = landing_override((1.0, 2.0, 3.0), (1.1, 2.1, 1.5), (0.0, 0.0, -0.4), gains)
    assert high.position == (1.0, 2.0, 1.5) and high.velocity == (0.0, 0.0, -0.5)
    assert not high.motors_off and not high.yaw_rate_mode
    low = landing_override((1.0, 2.0, 3.0), (1.0, 2.0, 0.2), (0.0, 0.0, -0.4), gains)
    assert -0.5 < low.velocity[2] < -0.2 and not low.motors_off
    down = landing_override((1.0, 2.0, 3.0), (1.0, 2.0, 0.01), (0.0, 0.0, -0.05), gains)
    assert down.motors_off and down.velocity == (0.0, 0.0, 0.0)
    bouncing = landing_override((1.0, 2.0, 3.0), (1.0, 2.0, 0.01), (0.0, 0.0, -0.5), gains)
    assert not bouncing.motors_off


def test_the_descent_on_the_imu_sinks_slowly_level_and_stops_on_the_ground():
    """Given the vehicle hovering at 1 m, tilted 10 deg, when only its IMU is used (attitude,
    rates, the specific force averaged over each 2 ms step), then the descent levels it,
    sinks at about 0.3 m/s, touches down below 0.5 m/s, sees the touchdown and stops the
    motors."""
    vehicle = load_vehicle('ardrone2')
    sim = airborne(vehicle, (0.0, 0.0, 1.0), quaternion=quaternion_from_euler(0.17, 0.0, 0.0))
    descent = ImuDescent(vehicle, speed=0.3)
    allocator = MotorAllocator(vehicle)
    speeds, landed_at = [], None
    for k in range(int(8 * RATE)):
        wrench = descent.update(1.0 / RATE, sim.quaternion, sim.mean_specific_force(),
                                sim.angular_velocity)
        if descent.landed and landed_at is None:
            landed_at = k / RATE
        command = [min(1.0, max(0.0, c)) for c in allocator.allocate(list(wrench), 'clip').command]
        sim.start_interval()
        hold(sim, command)
        if 1.0 < k / RATE and not sim.on_ground:
            speeds.append(sim.velocity[2])
    assert landed_at is not None and sim.on_ground and not sim.crashed
    assert np.median(speeds) == pytest.approx(-0.3, abs=0.05)
    assert sim.impact_speed < 0.5
    assert wrench == (0.0, 0.0, 0.0, 0.0)
    assert abs(sim.velocity[2]) < 1e-9 and max(abs(w) for w in sim.angular_velocity) < 0.3


def test_the_descent_on_the_imu_does_not_take_a_vehicle_that_never_sank_for_landed():
    """Given IMU samples of a vehicle held at hover (its descent commands not applied: an
    overloaded machine in real time, where the plant holds stale commands), then after 3 s
    the descent still commands a sink and does not stop the motors (a fresh-clone suite saw
    the motors stopped 1 s into the descent at 1 m: a 4.2 m/s fall)."""
    vehicle = load_vehicle('ardrone2')
    descent = ImuDescent(vehicle, speed=0.3)
    level, hover_force = quaternion_from_euler(0.0, 0.0, 0.0), (0.0, 0.0, GRAVITY)
    for _ in range(int(3 * RATE)):
        wrench = descent.update(1.0 / RATE, level, hover_force, (0.0, 0.0, 0.0))
    assert not descent.landed and wrench[0] > 0.0


def test_the_descent_on_the_imu_lands_when_the_impact_was_missed():
    """Given the descent on the IMU whose samples are lost in the last 1.5 cm before the
    touchdown (as in real time), so that the first one after them, taken at the impact,
    counts the impact's deceleration over the whole gap and the integrated speed overshoots
    upward, then it still lands: the ground carries the vehicle (the specific force stays at
    g while the thrust commanded is far below the weight), and the motors stop."""
    vehicle = load_vehicle('ardrone2')
    sim = airborne(vehicle, (0.0, 0.0, 1.0))
    descent = ImuDescent(vehicle, speed=0.3)
    allocator = MotorAllocator(vehicle)
    wrench, gap, landed_at, touchdown = None, 0.0, None, None
    for k in range(int(10 * RATE)):
        if touchdown is None and sim.on_ground:
            touchdown = k / RATE
        if touchdown is None and sim.position[2] < 0.015 and descent._sank:
            gap += 1.0 / RATE           # lost samples: the last command is held
        else:
            wrench = descent.update(gap + 1.0 / RATE, sim.quaternion, sim.mean_specific_force(),
                                    sim.angular_velocity)
            gap = 0.0
            if descent.landed and landed_at is None:
                landed_at = k / RATE
            elif touchdown is not None and k / RATE < touchdown + 0.1:
                overshoot = descent.vertical_speed
        command = [min(1.0, max(0.0, c)) for c in allocator.allocate(list(wrench), 'clip').command]
        sim.start_interval()
        hold(sim, command)
    assert touchdown is not None and sim.on_ground and not sim.crashed
    assert overshoot > 0.1, overshoot  # the speed rule alone never holds after such an impact
    assert landed_at is not None and landed_at < touchdown + 2.0, (landed_at, touchdown)
    assert wrench == (0.0, 0.0, 0.0, 0.0)


def test_the_ground_rule_does_not_land_a_vehicle_in_steady_descent():
    """Given IMU samples of a vehicle sinking steadily at the sink speed in the air (specific
    force g, the thrust of hover), the descent does not take it for landed."""
    vehicle = load_vehicle('ardrone2')
    descent = ImuDescent(vehicle, speed=0.3)
    level = quaternion_from_euler(0.0, 0.0, 0.0)
    descent.vertical_speed = -0.3       # sinking at the sink speed already
    for _ in range(int(5 * RATE)):
        wrench = descent.update(1.0 / RATE, level, (0.0, 0.0, GRAVITY), (0.0, 0.0, 0.0))
    assert not descent.landed and wrench[0] > 0.9 * vehicle.mass * GRAVITY

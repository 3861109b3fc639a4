"""RotorPy's SE3 controller on the peer circle; run by the peer environment's Python, never by
the project's (``./qt bench peer_circle`` creates that environment from tools/peer/rotorpy.lock).

Usage: rotorpy_circle.py JSON, where JSON gives rate [Hz], duration [s], window [s, s], radius
[m], frequency [Hz], center [m]. Prints one JSON line: rmse_m, max_error_m, steps_per_s.

Parity with the stack's side (docs/SCENARIOS.md, "Peer comparison"): RotorPy's Hummingbird with
the rotor aerodynamics (rotor drag, induced inflow, translational lift, flapping) set to zero,
because the stack's plant does not model them, and the parasitic drag isotropic at
0.5e-2 N/(m/s)^2 like the stack's ``quadratic_drag``; no sensor noise (the true state is fed
back); the vehicle starts at rest at the circle's first point with its rotors at hover speed;
motor lag 5 ms on both sides; the state is integrated by RotorPy's own solve_ivp (RK45) over
each control period.
"""
import json
import sys
import time

import numpy as np
from rotorpy.controllers.quadrotor_control import SE3Control
from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
from rotorpy.vehicles.hummingbird_params import quad_params
from rotorpy.vehicles.multirotor import Multirotor


def main():
    spec = json.loads(sys.argv[1])
    params = dict(quad_params, k_d=0.0, k_z=0.0, k_h=0.0, k_flap=0.0, c_Dz=quad_params['c_Dx'])
    g = 9.81
    hover_speed = np.sqrt(params['mass'] * g / (params['num_rotors'] * params['k_eta']))
    center = np.array(spec['center'], dtype=float)
    radius = float(spec['radius'])
    start = {'x': center + np.array([radius, 0.0, 0.0]), 'v': np.zeros(3),
             'q': np.array([0.0, 0.0, 0.0, 1.0]), 'w': np.zeros(3), 'wind': np.zeros(3),
             'rotor_speeds': np.full(4, hover_speed)}
    vehicle = Multirotor(params, initial_state=start, aero=True)
    controller = SE3Control(params)
    trajectory = ThreeDCircularTraj(center=center, radius=np.array([radius, radius, 0.0]),
                                    freq=np.array([spec['frequency'], spec['frequency'], 0.0]))
    dt = 1.0 / spec['rate']
    steps = int(round(spec['duration'] * spec['rate']))
    state = dict(start)
    errors, times = [], []
    began = time.perf_counter()
    for k in range(steps):
        t = k * dt
        flat = trajectory.update(t)
        errors.append(np.linalg.norm(state['x'] - flat['x']))
        times.append(t)
        state = vehicle.step(state, controller.update(t, state, flat), dt)
    wall = time.perf_counter() - began
    times, errors = np.array(times), np.array(errors)
    window = (times >= spec['window'][0]) & (times <= spec['window'][1])
    print(json.dumps({'rmse_m': float(np.sqrt(np.mean(errors[window] ** 2))),
                      'max_error_m': float(errors[window].max()),
                      'steps_per_s': steps / wall}))


if __name__ == '__main__':
    main()

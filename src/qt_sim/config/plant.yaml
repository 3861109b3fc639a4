# Defaults of the plant node (qt_sim). Every value is also the code's default; a scenario's
# own parameter file, loaded after this one, overrides them.
/**:
  ros__parameters:
    vehicle: ardrone2          # a file of qt_common/vehicles, or a path to one
    control_rate: 500.0        # [Hz] state publication, motor commands
    physics_rate: 1000.0       # [Hz] RK4 step (an integer multiple of control_rate)
    clock_rate: 50.0           # [Hz] /clock and sim/status
    lockstep: true             # wait for motors/command stamped t_k before each step
    command_timeout: 10.0      # [s] wall time to wait for it before holding the last command
    duration: 0.0              # [s] simulated time to stop at (0: never)
    autostart: true            # false: wait for a START event on sim/events
    initial_position: [0.0, 0.0, 0.0]  # [m] map (ENU); z = 0 rests on the ground
    initial_yaw: 0.0           # [rad]
    crash_speed: 1.5           # [m/s] ground impact speed that counts as a crash
    schedule: "[]"             # YAML list of timed events (see qt_sim/events.py)

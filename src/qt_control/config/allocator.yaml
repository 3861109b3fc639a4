# Defaults of the allocator node (qt_control).
/**:
  ros__parameters:
    vehicle: ardrone2
    mode: clip                 # inverse, clip, thesis_qp or wrench_qp (qt_control/allocation.py)
    thesis_weights: [1.0, 1.0, 1.0, 1.0e-6]  # thesis_qp: Q_i of (5.19) (thrust deviation, roll,
                               # pitch, yaw; the thesis gives none): yaw is given up first
    wrench_weights: [1.0, 1.0, 1.0, 1.0e-3]  # wrench_qp: W of the normalized residuals
    hold_steps: 50             # [steps] last good command held after a non-finite effort
    descent_fraction: 0.95     # [1] then every rotor at this fraction of the hover command
    controller_timeout: 10.0   # [s] wall time without control/nominal from a live (hung)
                               # controller while a state waits for its command: then a
                               # controlled descent (qt_control/descent.py); a killed controller
                               # is detected by the liveliness of control/nominal (qos.LIVELY)
    descent_speed: 0.5         # [m/s] sink rate of that descent (0.2 m/s in the last 0.4 m)
    odom_timeout: 0.3          # [s] real time: odom silent this long starts the descent on the
                               # IMU (level, a vertical speed loop on the integrated accelerometer)
    blind_descent_speed: 0.3   # [m/s] its sink rate

# The section 3.1.5 set-points flown by the four classical laws of Tables 3.1-3.2 over five
# seeds of the sensor noise (4 x 5 = 20 runs of ch3_setpoints_ns).
scenario: ch3_setpoints_ns
axes:
  controller.law: [linear_backstepping, nonlinear_backstepping, nested_saturation, hyperbolic]
  seed: range(1, 6)

# The safe/emergency supervisor's decision, obeyed by the controller and the allocator.
uint8 MODE_SAFE = 0               # S_M: nominal control, all four axes
uint8 MODE_EMERGENCY = 1          # E_M: yaw given up, spin at high yaw rate, recover altitude
uint8 MODE_SAFE_ZONE = 2          # E_M: flying to the safe-zone set-point
uint8 MODE_LANDING = 3            # E_M: descending to touch down
uint8 MODE_LANDED = 4

std_msgs/Header header

uint8 mode
bool compensation_enabled         # the allocator may add u_zeta
float64[4] rotor_effectiveness    # 1 - LoE per rotor, as the allocator should assume
string reason                     # why the mode was entered

# The reference the controller must fly instead of its nominal one (override = true in every
# emergency mode; false in SAFE, where the nominal reference stands).
bool override
geometry_msgs/Vector3 position    # [m] set-point in map (landing: the descending set-point)
geometry_msgs/Vector3 velocity    # [m/s] feed-forward (landing: (0, 0, -descent_rate))
bool yaw_rate_mode                # yaw given up: track yaw_rate, not a heading
float64 yaw_rate                  # [rad/s] psi_dot_d
bool motors_off                   # LANDED: the controller stops the motors

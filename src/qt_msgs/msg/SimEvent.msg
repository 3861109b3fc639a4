# A disturbance or fault injected into the simulated world, now or at a scheduled time.
uint8 ROTOR_LOSS = 0       # rotor loses effectiveness: rotor (1..4), value = LoE in [0, 1]
uint8 WIND = 1             # wind velocity vector [m/s] in map (value unused)
uint8 MASS_CHANGE = 2      # added mass value [kg] at body offset vector [m]
uint8 PUSH = 3             # impulse: vector [N s] applied at once, world frame
uint8 START = 4            # start the lockstep clock (sent by the bring-up when the graph is ready)
uint8 ODOM_DROPOUT = 5     # the position source stops: no odom for value [s] (0: to the end);
                           # imu and sim/ground_truth go on

std_msgs/Header header

uint8 kind
uint8 rotor                # 1..4 for ROTOR_LOSS, else 0
float64 value
geometry_msgs/Vector3 vector
float64 ramp_duration      # [s] 0 = step change

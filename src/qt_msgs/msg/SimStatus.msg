# The state of the simulated world, published by the plant.
std_msgs/Header header

uint64 step                     # control step index k (t_k = k / control_rate)
uint32 period_steps             # sim/status goes out every this many steps (and at the start,
                                # on a change, at the end)
bool running                    # the clock has started and not yet reached the duration
bool finished                   # the scenario's duration was reached; the plant stopped
bool on_ground
bool crashed
string crash_reason             # empty while not crashed
float64 impact_speed            # [m/s] largest ground impact speed so far
uint32 command_timeouts         # lockstep waits for motors/command that timed out
uint32 rejected_events          # invalid sim/events received
uint32 rejected_commands        # non-finite or out-of-range motor commands received
uint32 stale_commands           # real-time mode: steps integrated with a command that does not
                                # answer the state they started from (stamped t_k), so late
float64[4] rotor_loss_of_effectiveness  # the true LoE of each rotor now
float64 added_mass              # [kg]
geometry_msgs/Vector3 wind      # [m/s] wind velocity in map now

# What the allocator was asked for and what it could deliver, one per rotor command published.

# stamp: same as the RotorCommand it describes; frame_id: base_link (all wrenches in body axes).
std_msgs/Header header
# Demanded body wrench: force N (body axes; the world force command rotated by R^T, eq. 43),
# torque N m (body axes).
geometry_msgs/Wrench demanded
# Wrench the published rotor commands produce through the airframe's forward model
# (eq. 26 / 39), same frame and units.
geometry_msgs/Wrench achieved
# Per rotor (rotor order of the airframe): true when its command sits at a limit
# (command_min or command_max), or when the rotor is marked failed.
bool[] saturated
# True when the demanded wrench is achieved within limits (achieved == demanded).
bool feasible
# True when the allocator is commanding the airframe's safe output (stale or missing odometry
# or wrench input, or disarmed); the rotor commands are then the airframe's safe_command.
bool failsafe
# Which solve produced the commands: "exact" (eq. 43 / eq. 32-34), "prioritized"
# (torque first, then the weight-holding force, then the rest), or "failsafe".
string method
# Human-readable reason for failsafe or infeasibility; empty when feasible and not failsafe.
string reason
# Wall-clock time spent in the allocation solve, s.
float64 solve_time

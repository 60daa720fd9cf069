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
# True when the commands do not come from the controllers' demand: state is one of hold, land,
# odometry_grace, descent, landed (docs/architecture.md, "Failsafes").
bool failsafe
# The allocator's failsafe state: nominal, hold, land, odometry_grace, descent or landed.
string state
# Which solve produced the commands: "exact" (eq. 43 / eq. 32-34), "prioritized"
# (torque first, then the weight-holding force, then the rest); in failsafe: "fallback" (the
# allocator's own hold/land controller), "thrust_axis" (the same after a rotor failure),
# "descent" (open loop, no odometry) or "safe" (the airframe's safe_command: motors off).
string method
# Human-readable reason for failsafe ("<state>: <why>") or infeasibility; empty when feasible and
# not failsafe.
string reason
# Wall-clock time spent in the allocation solve, s.
float64 solve_time

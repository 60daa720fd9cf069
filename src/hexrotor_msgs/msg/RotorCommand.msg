# One command per rotor, in the rotor order of the airframe file (config/airframes/NAME.yaml).
# The airframe says how many rotors there are: a receiver rejects a message whose `values`
# length differs from its airframe's rotor count.

# `values` are rotor spin speeds, rad/s, >= 0 (fixed-pitch / variable-speed rotors, paper eq. 35).
uint8 MODE_ROTOR_SPEED = 0
# `values` are collective pitch angles, rad, signed (variable-pitch / fixed-speed rotors, eq. 16).
uint8 MODE_COLLECTIVE_PITCH = 1

# stamp: the time of the odometry sample this command answers (the lockstep simulator and the
# latency benchmark match on it); frame_id: the body frame, base_link.
std_msgs/Header header
# One of the MODE_* constants above; it must match the airframe's rotor kind.
uint8 mode
# Command of rotor i (i = 0 .. rotor_count-1), unit given by `mode` (rad/s or rad).
float64[] values

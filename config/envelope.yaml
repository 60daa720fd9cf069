# The flight envelope (ROS 2 parameter file; every node reads the /** section). Checked by
# hexrotor_control/control/envelope.py (envelope_from_params) at start and on live changes: a
# fence min not below its max, a limit that is not a positive number, or a vertical acceleration
# the airframe cannot produce at level hover is refused with the reason.
#
# Where each limit acts (docs/architecture.md, "Flight envelope"): the position controller clamps
# the reference position into the fence (a setpoint or trajectory point outside it is clamped, with
# a warning naming both positions), limits the velocity setpoint of eq. 53 written as a cascade
# (v_sp = r'_d - c/(2 xi) (r - r_d)) to the speeds below and the commanded acceleration to the
# accelerations below. Defaults follow PX4's multicopter defaults (MPC_XY_CRUISE, MPC_Z_VEL_MAX_UP,
# MPC_Z_V_AUTO_DN, MPC_ACC_HOR_MAX, MPC_ACC_UP_MAX, MPC_ACC_DOWN_MAX, MC_ROLLRATE_MAX) and leave
# the paper's maneuvers untouched: with Table 3 gains the Sec. VIII.B step (1 m, -1.7 m) commands
# at most 1.77 m/s (c / (2 xi) |step|) and 3.1 m/s^2 (c^2 |step|, at its onset) and flies 1.26 m/s;
# the Sec. VIII.C attitude step peaks at 1.30 rad/s.
/**:
  ros__parameters:
    envelope:
      fence:                       # geofence box, world frame odom (ENU), m; a closed box
        min: [-50.0, -50.0, 0.0]   # m: x, y, z lower corner; z min is the ground
        max: [50.0, 50.0, 30.0]    # m: x, y, z upper corner; z max is the ceiling
      max_speed:                   # velocity setpoint limits, m/s
        horizontal: 5.0            # m/s, norm of the x-y velocity setpoint (PX4 MPC_XY_CRUISE 5)
        vertical_up: 3.0           # m/s, climb (PX4 MPC_Z_VEL_MAX_UP 3)
        vertical_down: 1.5         # m/s, descent (PX4 MPC_Z_V_AUTO_DN 1.5)
      max_acceleration:            # commanded acceleration limits (PD + feed-forward + integral), m/s^2
        horizontal: 5.0            # m/s^2, norm of the x-y acceleration (PX4 MPC_ACC_HOR_MAX 5)
        vertical_up: 4.0           # m/s^2, upward, on top of holding the weight (PX4 MPC_ACC_UP_MAX 4)
        vertical_down: 3.0         # m/s^2, downward: the thrust may drop to m (g - 3) (PX4 MPC_ACC_DOWN_MAX 3)
      max_attitude_rate: 3.84      # rad/s (PX4 MC_ROLLRATE_MAX 220 deg/s): slew.max_rate may not exceed it; a
                                   # trajectory point's body-rate feed-forward is scaled down to it

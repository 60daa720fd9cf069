# Controller gains (ROS 2 parameter file). The controllers run once per odometry sample (the
# simulator's rate), so there is no controller rate here. Table 3 defaults; the laws are in
# hexrotor_control/control/laws.py (eq. 53, 55, 58, 59). Values are checked by
# control/parameters.py (negative / NaN -> error naming the parameter), also on live changes.
position_controller:
  ros__parameters:
    damping_ratio: 0.7                     # xi (Table 3, eq. 53-54)
    natural_frequency: 1.2566370614359172  # c = 2 pi 0.2 rad/s (Table 3)
    integral_gain: 0.0                     # k_i, 1/s^3, on int (r - r_d) dt; 0 = off (the paper has none)
    integral_limit: 2.0                    # m/s^2 per axis: anti-windup clamp on |k_i int e dt|
    odom_timeout: 0.5                      # s: no odometry arrival for this long -> no output (integral reset)
    max_trajectory_points: 1000            # a setpoint/trajectory with more points is refused unread (<= 10000)
attitude_controller:
  ros__parameters:
    rate_gain: 1.2566370614359172          # d = 2 pi 0.2 1/s (Table 3, eq. 55-58); or [dx, dy, dz]
    attitude_gain: 6.283185307179586       # e = 2 pi 1/s (Table 3, Fig. 11); or [ex, ey, ez]
    slew:                                  # limits of the slew (reference.mode: slew)
      max_rate: 0.5                        # rad/s
      max_acceleration: 0.5                # rad/s^2
    reference:
      mode: slew                           # step (raw setpoint, the paper) | slew (the slew above, Sec. VII feed-forward)
    attitude_margin: 0.05                  # 0 <= m < 0.5: a setpoint attitude whose hover commands come closer than this
                                           # share of a rotor's range (in v^2, or pitch) to a limit is replaced by the
                                           # nearest one that keeps it (allocation/hover_attitudes.py), with a warning
    odom_timeout: 0.5                      # s: no odometry arrival for this long -> no output
    max_trajectory_points: 1000            # a setpoint/trajectory with more points is refused unread (<= 10000)

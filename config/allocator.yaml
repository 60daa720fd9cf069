# Allocator node (ROS 2 parameter file): demanded wrench -> rotor commands (paper Sec. III,
# eq. 26-43). Node: hexrotor_control/nodes/allocator.py; settings, pairing, the eq. 43 demand and
# the solvers: hexrotor_control/allocation/. The airframe (airframe.*) is the file given with
# --params-file, taken as a whole; with none, config/airframes/paper_hexrotor.yaml.
# Every value below is checked at start and on live changes (a bad one is refused, with reason).
allocator:
  ros__parameters:
    allocation:
      # auto:        exact inverse (eq. 43 / eq. 31-34) when it is within the command limits, else
      #              prioritized - the default.
      # prioritized: always the lexicographic solve: torque first, then the force along `up`
      #              (the weight-holding one), then the rest of the force; never clips.
      # exact:       COMPARISON MODE ONLY - the paper's plain inverse with the commands CLIPPED to
      #              the limits (fixed pitch: negative v^2 -> 0). This is the baseline that loses
      #              the vehicle in the Sec. VIII.C maneuver; never fly it.
      method: auto
      # Body-axes direction that holds the weight, for the prioritized solve:
      # weight: R^T e_z, the world vertical in body axes (default); force: the demanded force.
      up_source: weight
    # Rotors known to have failed, held at airframe.safe_command (and reported saturated): 1-based
    # rotor numbers in the airframe's rotor order; [0] = none (ROS parameter files cannot hold an
    # empty list). A failed rotor is a failsafe: hold, then land on the thrust axis that is left.
    failed_rotors: [0]
    # Watchdogs on the STEADY clock of arrival (independent of use_sim_time); what follows a stale
    # input is the failsafe state machine below (docs/architecture.md, "Failsafes").
    odom_timeout: 0.5     # s, (0, 2]: odometry older than this (or its stamp frozen this long) is stale
    wrench_timeout: 0.5   # s, (0, 2]: force_cmd and torque_cmd each
    failsafe_rate: 20.0   # Hz, [1, 500]: watchdog checks, open-loop descent and motors-off commands
    # Failsafes that land. Nothing is sent until odometry, force_cmd and torque_cmd are fresh.
    # controller output stale / not pairing -> hold (the allocator's own fallback from odometry)
    # -> land -> landed (motors off); odometry stale -> last command for odometry_grace -> open-loop
    # descent -> motors off; a rotor failure (rotor_state vs command) -> hold and land on the
    # thrust axis the other rotors leave. Bounds: hexrotor_control/safety/config.py.
    failsafe:
      hold_time: 5.0                     # s: hold before landing (PX4's failsafe hold delay is 5 s too)
      land_speed: 0.5                    # m/s: closed-loop landing speed
      odometry_grace: 0.2                # s: last command kept after odometry went stale
      progress_timeout: 0.5              # s: inputs arrive but nothing was allocated for this long -> fault
      land_detect_gap: 0.3               # m: landing reference this far below the vehicle ...
      land_detect_speed: 0.15            # m/s: ... while slower than this ...
      land_detect_time: 0.5              # s: ... for this long = landed (motors off)
      descent_touchdown_speed: 0.7       # m/s: open-loop descent: aimed-for touchdown speed at the fence floor
      descent_brake_acceleration: 1.0    # m/s^2: the last known velocity is braked at this
      descent_max_time: 60.0             # s: motors off after this long in any case
      position_damping: 1.0              # fallback eq. 53: xi
      position_frequency: 1.2            # fallback eq. 53: c, rad/s
      attitude_gain: 3.0                 # fallback eq. 58: e, 1/s (toward level at the current heading)
      rate_gain: 6.0                     # fallback eq. 55: d, 1/s
      tilt_gain: 20.0                    # thrust-axis fallback: tilt stiffness, 1/s^2
      tilt_rate_gain: 9.0                # thrust-axis fallback: tilt damping, 1/s
      tilt_lookahead: 0.2                # s, [0, 0.5]: tilt controlled at the attitude predicted this far
                                         # ahead (the spin while the motors lag); robust to 60 ms of delay
      rotor_detect: true                 # detect rotor failures on rotor_state
      rotor_detect_threshold: 0.15       # |measured - expected| > this share of the command range ...
      rotor_detect_time: 0.05            # s: ... this long -> the rotor has failed (latched)
    # Frame ids: force_cmd must be in world_frame, torque_cmd in body_frame (an empty frame id is
    # accepted as the expected one); rotor_cmd and allocation/status are stamped body_frame.
    world_frame: odom
    body_frame: base_link

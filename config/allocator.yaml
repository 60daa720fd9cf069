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
    # Rotors held at airframe.safe_command (and reported saturated): 1-based rotor numbers in
    # the airframe's rotor order; [0] = none (ROS parameter files cannot hold an empty list).
    failed_rotors: [0]
    # Watchdogs on the STEADY clock of arrival (independent of use_sim_time): odometry or either
    # wrench command older than this, or never received -> airframe.safe_command, status failsafe.
    odom_timeout: 0.5     # s
    wrench_timeout: 0.5   # s, force_cmd and torque_cmd each
    failsafe_rate: 20.0   # Hz: watchdog check and safe-command publication rate (steady clock)
    # Frame ids: force_cmd must be in world_frame, torque_cmd in body_frame (an empty frame id is
    # accepted as the expected one); rotor_cmd and allocation/status are stamped body_frame.
    world_frame: odom
    body_frame: base_link

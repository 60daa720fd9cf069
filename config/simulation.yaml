# Simulator settings (hexrotor_sim): the dynamics core reads these via
# hexrotor_sim.sim_config.simulation_config_from_params; the simulator node declares them.
# Every disturbance is off by default. None of the disturbances, the ground plane or the
# failures are in the paper (Sec. IV models an ideal vehicle in free space).
# ROS 2 parameter files cannot hold empty lists, so "no failures" is failure_rotors: [0].
simulator:
  ros__parameters:
    # How the node runs (hexrotor_sim.sim_config.RunConfig; the lockstep protocol: docs/architecture.md).
    # Read at start: a live change is validated and refused (restart the simulator to change it).
    mode: realtime                       # realtime (wall timer paces the physics) | lockstep
                                         # (one control period per rotor_cmd answering the last odom)
    control_rate: 200.0                  # Hz, odometry rate = one control period (5 ms)
    publish_clock: false                 # publish /clock (sim time) for nodes with use_sim_time
    lockstep_timeout: 1.0                # s wall, lockstep: no answer this long -> republish the sample,
                                         # warn and count it (simulator/status), and keep waiting
    lockstep_advance_on_timeout: false   # true: advance with the last command instead (the run then
                                         # depends on wall time; for interactive use only)
    start_hovering: false                # true: rotors start at the level-hover commands of the
                                         # initial attitude (initial_position may then be in the air)
    duration: 0.0                        # s of sim time after which the node exits 0; 0 = forever
    rotor_cmd_loss:                      # realtime: no valid rotor_cmd for `timeout` -> the vehicle's own
                                         # signal-loss failsafe (hexrotor_sim/command_loss.py)
      timeout: 0.5                       # s, (0, 5]
      action: land                       # land: hold hold_time, then land at land_speed, motors off on the
                                         # ground (PX4 lands on offboard loss) | stop: ESCs stop | hold: keep
                                         # the last command (comparison only: flies on open loop)
      hold_time: 2.0                     # s
      land_speed: 0.5                    # m/s
    start_subscribers: 0                 # publish nothing and do not advance until odom has this many
                                         # matched subscribers (e.g. 3: both controllers + the allocator)
    simulation:
      dt: 0.001                          # s, fixed RK4 step (1 kHz)
      ground:
        enabled: true                    # flat ground plane; the vehicle rests on it
        height: 0.0                      # m, ENU z of the ground
      drag: 0.0                          # N/(m/s), linear drag on velocity relative to the air
      wind: [0.0, 0.0, 0.0]              # m/s, constant wind, ENU
      gust:
        std: [0.0, 0.0, 0.0]             # m/s, stationary gust std dev per ENU axis (0 = off)
        time_constant: 2.0               # s, gust correlation time (Ornstein-Uhlenbeck)
        seed: 0                          # gust random seed (deterministic runs)
      noise:                             # odometry noise std devs (measurements only)
        position: 0.0                    # m, per axis
        velocity: 0.0                    # m/s, per axis
        attitude: 0.0                    # rad, small rotation per body axis
        rate: 0.0                        # rad/s, per body axis
        seed: 0                          # noise random seed
      failure_rotors: [0]                # rotors 1..m (paper numbering) that fail; 0 = none
      failure_times: [0.0]               # s, when each listed rotor fails (parallel list)
      external_force: [0.0, 0.0, 0.0]    # N, constant extra force, ENU
      external_torque: [0.0, 0.0, 0.0]   # N m, constant extra torque, body axes
      initial_position: [0.0, 0.0, 0.0]  # m, ENU start position (on the ground unless start_hovering)
      initial_yaw: 0.0                   # rad, heading about world up from the level attitude

# The paper's vehicle (Sec. VIII): orthogonal face-centred type-I hexrotor, arm a = 0.3 m,
# fixed-pitch / variable-speed rotors. ROS 2 parameter file: every node and tool reads it.
# Coefficients: Table 1 with the exponents restored (k1 = 5e-5, k2 = 1e-6); why, and the
# as-printed values, in docs/paper-notes.md and paper_hexrotor_table1_as_printed.yaml.
/**:
  ros__parameters:
    airframe:
      name: paper_hexrotor
      rotor_kind: fixed_pitch          # thrust k1 v^2 >= 0 (eq. 35), one-directional
      mass: 5.006                      # kg (Sec. VIII)
      gravity: 9.81                    # m/s^2
      # J_b, body axes, row-major, kg m^2 (Sec. VIII)
      inertia: [0.2, 0.05, 0.05,
                0.05, 0.2, 0.05,
                0.05, 0.05, 0.2]
      # X_r columns (eq. 6, a = 0.3 m): x, y, z of rotors 1..6, body axes, m
      rotor_positions: [ 0.3,  0.0, -0.3,
                         0.0,  0.3, -0.3,
                        -0.3,  0.3,  0.0,
                        -0.3,  0.0,  0.3,
                         0.0, -0.3,  0.3,
                         0.3, -0.3,  0.0]
      # N_r columns (eq. 7): unit thrust axes of rotors 1..6, body axes
      rotor_axes: [0.0, 1.0, 0.0,
                   1.0, 0.0, 0.0,
                   0.0, 0.0, 1.0,
                   0.0, 1.0, 0.0,
                   1.0, 0.0, 0.0,
                   0.0, 0.0, 1.0]
      # spin sign about the axis (+1 anticlockwise); the only choice matching eq. 24/38/42/49
      rotor_spins: [1.0, -1.0, 1.0, -1.0, 1.0, -1.0]
      thrust_coefficient: 5.0e-5       # k1, N/(rad/s)^2
      torque_coefficient: 1.0e-6       # k2, N m/(rad/s)^2
      command_min: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]            # rad/s
      command_max: [900.0, 900.0, 900.0, 900.0, 900.0, 900.0]  # rad/s: a pair carries 1.65 mg
      safe_command: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]          # rad/s, disarmed / failsafe
      motor_time_constant: 0.1         # s (Sec. VIII)
      rotor_inertia: 0.0               # kg m^2; the paper's simulation neglects it (eq. 51)

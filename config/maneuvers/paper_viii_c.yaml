# Sec. VIII.C of the paper on the bidirectional (variable-pitch) airframe: from level hover at
# (0, 0, 5) an attitude step to level o Rx(22.5 deg) Ry(0) Rz(45 deg) (rotations about the body
# axes in turn; hexrotor_bringup.analysis.scenarios.attitude_step_target), raw step reference.
# The same flight `make demo` flies second. Criteria: bands around what the chain flies today
# (zeta 0.216, omega_n 2.082 rad/s, final error 0.006 deg; the paper: 0.25, 1.85).
name: paper_viii_c
description: "Sec. VIII.C attitude step, bidirectional (variable-pitch) rotors, step attitude reference"
airframe: paper_hexrotor_variable_pitch
duration: 20.0
start: {position: [0.0, 0.0, 5.0], yaw_deg: 0.0}
parameters:
  attitude_controller: {reference.mode: step}
setpoints:
  - {t: 0.0, pose: {position: [0.0, 0.0, 5.0], attitude: {from_level: {body_xyz_deg: [22.5, 0.0, 45.0]}}}}
criteria:
  - {metric: step1.attitude.damping_ratio, min: 0.20, max: 0.23}
  - {metric: step1.attitude.natural_frequency, min: 2.03, max: 2.13}
  - {metric: attitude_error_deg.final, max: 0.05}
  - {metric: position_error.final, max: 0.01}
  - {metric: failsafe.seconds, max: 0.0}

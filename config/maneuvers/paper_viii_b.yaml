# Sec. VIII.B of the paper: a translation step of +1 m in X and -1.7 m in Y from level hover at
# (0, 0, 5), flown with the raw step attitude reference (reference.mode step) as in the paper.
# The same flight `make demo` flies first. The criteria are bands around what the node chain
# flies today (zeta 0.693, omega_n 1.404 rad/s on both axes; the paper: 0.69, 1.4).
name: paper_viii_b
description: "Sec. VIII.B translation step (+1 m X, -1.7 m Y), step attitude reference"
airframe: paper_hexrotor
duration: 15.0
start: {position: [0.0, 0.0, 5.0], yaw_deg: 0.0}
parameters:
  attitude_controller: {reference.mode: step}
setpoints:
  - {t: 0.0, pose: {position: [1.0, -1.7, 5.0], attitude: level}}
criteria:
  - {metric: step1.position_x.damping_ratio, min: 0.68, max: 0.71}
  - {metric: step1.position_x.natural_frequency, min: 1.38, max: 1.43}
  - {metric: step1.position_y.damping_ratio, min: 0.68, max: 0.71}
  - {metric: step1.position_y.natural_frequency, min: 1.38, max: 1.43}
  - {metric: position_error.final, max: 0.005}
  - {metric: attitude_error_deg.max, max: 0.5}
  - {metric: failsafe.seconds, max: 0.0}

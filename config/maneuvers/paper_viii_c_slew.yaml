# Sec. VIII.C on the one-directional (fixed-pitch) paper airframe with the users' defaults: the
# feasibility-aware slew reference (reference.mode slew) and the auto allocator. The step target
# is flown as a limited slew with feed-forward and never asks for an infeasible command: 0.21 m
# excursion. `make demo`'s fifth flight; criteria: bands around the figures pinned today.
name: paper_viii_c_slew
description: "Sec. VIII.C attitude step, one-directional rotors, slew reference + auto allocator (the defaults)"
airframe: paper_hexrotor
duration: 20.0
start: {position: [0.0, 0.0, 5.0], yaw_deg: 0.0}
parameters:
  attitude_controller: {reference.mode: slew}
  allocator: {allocation.method: auto}
setpoints:
  - {t: 0.0, pose: {position: [0.0, 0.0, 5.0], attitude: {from_level: {body_xyz_deg: [22.5, 0.0, 45.0]}}}}
criteria:
  - {metric: position_error.max, max: 0.25}
  - {metric: position_error.final, max: 0.01}
  - {metric: attitude_error_deg.final, max: 0.05}
  - {metric: failsafe.seconds, max: 0.0}

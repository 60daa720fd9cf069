# Sec. VIII.C on the one-directional (fixed-pitch) paper airframe, raw step attitude reference,
# with the prioritized allocator (allocation.method auto: the exact inverse when within limits,
# else torque first, then the force along the world vertical). The vehicle is kept: the traded
# force costs a 2.12 m excursion, then it returns. `make demo`'s fourth flight; criteria: bands
# around the figures pinned today (2.12 m, final attitude error 0.006 deg in process).
name: paper_viii_c_prioritized
description: "Sec. VIII.C attitude step, one-directional rotors, prioritized allocator (auto)"
airframe: paper_hexrotor
duration: 20.0
start: {position: [0.0, 0.0, 5.0], yaw_deg: 0.0}
parameters:
  attitude_controller: {reference.mode: step}
  allocator: {allocation.method: auto}
setpoints:
  - {t: 0.0, pose: {position: [0.0, 0.0, 5.0], attitude: {from_level: {body_xyz_deg: [22.5, 0.0, 45.0]}}}}
criteria:
  - {metric: position_error.max, min: 1.9, max: 2.4}
  - {metric: position_error.final, max: 0.05}
  - {metric: attitude_error_deg.final, max: 0.1}
  - {metric: failsafe.seconds, max: 0.0}

# Sec. VIII.C on the one-directional (fixed-pitch) paper airframe with the paper's plain eq. 43
# allocation, its thrust clipped at zero (allocation.method exact: a comparison mode, never fly it).
# The attitude step asks for negative thrust; the clipped inverse loses the vehicle, which hits
# the ground. The criteria assert exactly that outcome (what `make demo` shows as its third flight).
name: paper_viii_c_clipped
description: "Sec. VIII.C attitude step, one-directional rotors, plain eq. 43 clipped: the vehicle is lost"
airframe: paper_hexrotor
duration: 20.0
start: {position: [0.0, 0.0, 5.0], yaw_deg: 0.0}
parameters:
  attitude_controller: {reference.mode: step}
  allocator: {allocation.method: exact}
setpoints:
  - {t: 0.0, pose: {position: [0.0, 0.0, 5.0], attitude: {from_level: {body_xyz_deg: [22.5, 0.0, 45.0]}}}}
criteria:
  - {metric: position_error.max, min: 2.0}          # lost: 8.2 m in process (on the ground)
  - {metric: attitude_error_deg.final, min: 10.0}   # never reaches the target

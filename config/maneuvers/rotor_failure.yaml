# Hover level at 3 m; rotor 3 fails at t = 8 s (simulated: it stops). The allocator detects it
# from rotor_state (about 0.1 s), holds position on the thrust axis the other five rotors leave
# (failsafe.hold_time, 5 s), then lands at failsafe.land_speed (0.5 m/s) and stops the motors on
# the ground (docs/architecture.md, "Watchdogs and failsafes"). In process it is on the ground
# 20 s into the flight; 30 s leaves room. Rotor numbers as simulation.failure_rotors: 1..6.
name: rotor_failure
description: "Hover at 3 m, rotor 3 fails at 8 s: thrust-axis hold, then landing"
airframe: paper_hexrotor
duration: 30.0
start: {position: [0.0, 0.0, 3.0], yaw_deg: 0.0}
setpoints:
  - {t: 0.0, pose: {position: [0.0, 0.0, 3.0], attitude: level}}
faults:
  - {t: 8.0, fail_rotor: 3}
criteria:
  - {metric: failsafe.seconds, min: 5.0}   # the failsafe took over (and held at least its hold_time)

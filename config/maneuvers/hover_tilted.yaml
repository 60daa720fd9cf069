# Hover tilted, what only a fully actuated vehicle can do: climb from 2 m to (2, 1, 5) with a
# minimum-jerk move, then roll the reference plane 25 deg (about the heading's x axis) with a
# 4 s minimum-jerk attitude trajectory, hold position and tilt for 7 s, and roll back to level.
# A conventional multirotor tilted like this would accelerate sideways at g tan(25 deg) = 4.6 m/s^2.
# The paper airframe can carry at least 30.5 deg in every tilt direction with the attitude
# controller's default attitude_margin 0.05 (hexrotor airframe info), so no attitude is replaced.
name: hover_tilted
description: "Climb to (2, 1, 5), roll 25 deg and hold position there, roll back to level"
airframe: paper_hexrotor
duration: 24.0
start: {position: [0.0, 0.0, 2.0], yaw_deg: 0.0}
setpoints:
  - {t: 0.0, trajectory: {minimum_jerk: {duration: 4.0, position: [2.0, 1.0, 5.0], attitude: level}}}
  - {t: 5.0, trajectory: {minimum_jerk: {duration: 4.0, attitude: {tilted: {roll_deg: 25.0}}}}}
  - {t: 16.0, trajectory: {minimum_jerk: {duration: 4.0, attitude: level}}}
criteria:
  - {metric: position_error.max, max: 0.2}
  - {metric: position_error.final, max: 0.01}
  - {metric: attitude_error_deg.max, max: 1.5}
  - {metric: attitude_error_deg.final, max: 0.3}
  - {metric: failsafe.seconds, max: 0.0}

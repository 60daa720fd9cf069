# A horizontal figure-eight at constant level attitude, 6 m x 3 m around the start point at 5 m:
# two laps of 10 s at full speed. The phase rate rises and falls smoothly (minimum-jerk over the
# 3 s ramps), so the eight starts and ends at rest at the start point, which is then held.
# Peaks: 2.7 m/s, 2.5 m/s^2 (config/envelope.yaml allows 5 m/s and 5 m/s^2 horizontally).
# Sampled every 25 ms: 921 trajectory points (the controllers take up to max_trajectory_points, 1000).
name: figure_eight
description: "Figure-eight 6 m x 3 m at 5 m altitude, level attitude, two laps, from rest to rest"
airframe: paper_hexrotor
duration: 27.0
start: {position: [0.0, 0.0, 5.0], yaw_deg: 0.0}
sample_period: 0.025
setpoints:
  - {t: 0.0, pose: {position: [0.0, 0.0, 5.0], attitude: level}}
  - t: 1.0
    trajectory:
      figure_eight: {center: [0.0, 0.0, 5.0], size: [6.0, 3.0], period: 10.0, laps: 2, ramp: 3.0, attitude: level}
criteria:
  - {metric: position_error.max, max: 0.25}
  - {metric: position_error.final, max: 0.01}
  - {metric: attitude_error_deg.max, max: 0.1}   # level held while translating at 2.7 m/s
  - {metric: failsafe.seconds, max: 0.0}

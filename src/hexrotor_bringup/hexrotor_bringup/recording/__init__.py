"""Session recording: rosbag2 (MCAP) bags a real ROS 2 Jazzy reads, written without rosbag2.

- :mod:`.types` — the typestore (Jazzy types + hexrotor_msgs): message definitions, type hashes.
- :mod:`.bag_writer` — the crash-safe bag writer (no rclpy).
- :mod:`.bag_files` — reading a bag, complete or cut short, and repairing it (no rclpy).
- :mod:`.session_metadata` — what flew: parameters, airframe, source revision; ``read_session_metadata``.
- :mod:`.recorder` — the rclpy recording node behind ``hexrotor record``; ``start_recorder_process``.
"""

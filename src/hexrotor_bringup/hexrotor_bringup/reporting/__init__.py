"""Flight reports from a recorded bag alone: `hexrotor report BAG` (docs/reports.md). No ROS runtime."""

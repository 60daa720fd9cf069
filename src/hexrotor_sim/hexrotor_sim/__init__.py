"""hexrotor_sim: rigid-body dynamics core (no rclpy) and the simulator node."""

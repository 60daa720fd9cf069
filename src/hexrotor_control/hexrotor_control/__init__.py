"""hexrotor_control: math core (no rclpy) and the controller/allocator nodes."""

"""Failsafes that land: the state machine, the allocator's own fallback controllers, the
open-loop descent and rotor-failure detection (no rclpy; docs/architecture.md, "Failsafes")."""

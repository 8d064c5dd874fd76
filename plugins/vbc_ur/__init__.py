"""UR5e actuator for motion-based communication: kinematics, pre-flight, ur_rtde, loopback."""

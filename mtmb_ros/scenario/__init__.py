"""Situations (posture, wall, fault, fault-time snapshot) and episodes (evaluate a command on a task)."""

"""Talos description (MuJoCo and Pinocchio) and leg faults."""

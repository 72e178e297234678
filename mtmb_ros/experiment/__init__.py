"""Experiments: configuration, the ask/tell loop over evaluators, results folders, plots (no ROS)."""

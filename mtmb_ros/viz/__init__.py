"""Rendering episodes and archives (no rclpy): recording, headless OpenGL, snapshots, video, figures."""

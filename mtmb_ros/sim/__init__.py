"""MuJoCo side: scene (floor, wall) and the simulator with its stop rules."""

"""Controllers of the robot side: NumPy in, NumPy out; no middleware, no simulator."""

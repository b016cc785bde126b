"""Motion in arcs: the arc basis, t_min, the shared segment helpers, the Trajectory and its drive peaks."""

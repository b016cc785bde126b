"""The axis: its file (config), its motor model (model) and its limits and move (limits)."""

"""Verification: the IPOPT referee, seeded random problems and the planner benchmark."""

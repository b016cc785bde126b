"""The rig: controller settings, the simulated closed loop, excitation, identification, demo and machine cycles."""

"""Subcommands of the `emtraj` command line (see emtraj.cli)."""

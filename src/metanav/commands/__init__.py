"""Subcommands of the metanav command line (see metanav.cli)."""

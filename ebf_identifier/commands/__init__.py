"""Subcommands of the ebf_identifier command line (one module each)."""

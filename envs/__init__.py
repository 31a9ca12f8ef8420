"""Registered vicbench environments."""

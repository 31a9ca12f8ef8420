"""Kinesthetic teaching: admittance interface, simulated teacher, recording sessions."""

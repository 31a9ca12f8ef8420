"""vicbench.control."""

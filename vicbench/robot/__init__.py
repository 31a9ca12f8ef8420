"""vicbench.robot."""

"""vicbench.optimize."""

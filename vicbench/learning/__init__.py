"""vicbench.learning."""

"""Test oracles: independent implementations the compiled kernels are held equal to (``oracles.*``)."""

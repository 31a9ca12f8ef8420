"""vicbench: variable impedance control benchmark on the MOCA mobile manipulator."""

from __future__ import annotations

__version__ = "0.1.0"

from vicbench.errors import ConfigError, DataFormatError, NotImplementedModeError, VicbenchError

__all__ = ["ConfigError", "DataFormatError", "NotImplementedModeError", "VicbenchError", "__version__"]

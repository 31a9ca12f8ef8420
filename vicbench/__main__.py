"""``python -m vicbench``: the ``vicbench`` command (:func:`vicbench.cli.main`)."""

from __future__ import annotations

import sys

from vicbench.cli import main

if __name__ == "__main__":
    sys.exit(main())

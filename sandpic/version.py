"""The version of sandpic, on the lowest floor so that any module may record it without
importing the package's top (``sandpic/__init__.py``, which names the public API)."""

import os

__all__ = ["PACKAGE", "__version__"]

__version__ = "0.1.0"

#: The folder of the ``sandpic`` package (its git checkout, for a run's provenance).
PACKAGE = os.path.dirname(os.path.abspath(__file__))

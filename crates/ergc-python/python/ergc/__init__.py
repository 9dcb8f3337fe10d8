"""ergc from Python: the native module's functions and classes (docs/python.md), and `ergc.gym`,
a Gymnasium safety filter that imports Gymnasium only when it is imported."""

from .ergc import *  # noqa: F401,F403
from .ergc import __all__, __doc__, __version__  # noqa: F401

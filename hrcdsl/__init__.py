"""hrcdsl: a declarative task language for physical human-robot collaboration.

``import hrcdsl`` is light: it never imports pybullet, torch or pygls. The
public entry points live in :mod:`hrcdsl.api`.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]

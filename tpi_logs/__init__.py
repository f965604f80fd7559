"""tpi-logs: imitate a demonstrated arm path in a new scene from one recorded demonstration."""

__version__ = "0.1.0"

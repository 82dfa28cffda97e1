"""ddmr: motion control of differential-drive mobile robots."""

__version__ = "0.2.0"

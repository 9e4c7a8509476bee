"""An example third-party plugin for ppsframework (see README.md)."""

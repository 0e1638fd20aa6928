"""Shipped YAML presets: log configurations (``logs/``) and flight sequences (``sequences/``)."""

"""The validation tool: ``python -m scripts.validate DATA``."""

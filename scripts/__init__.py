"""Demo and benchmark code (not shipped in the extension). Run from the repository root:
``python -m scripts.demo`` and ``python -m scripts.bench`` (``make demo`` / ``make bench``)."""

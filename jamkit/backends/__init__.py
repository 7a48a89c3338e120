"""Optional engines that build jamkit's scenes elsewhere, for cross-checks (``jamkit.backends.pymunk``).

The core never imports this package; each backend needs its own extra (``pip install jamkit[pymunk]``).
"""

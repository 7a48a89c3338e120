"""jamkit's version, in a module of its own so that any module (and pyproject.toml) can read it without
importing the package face."""

__version__ = "0.1.0"

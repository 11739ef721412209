"""The package version, in one place (``specbasis.__version__``, ``specbasis --version``)."""

__version__ = "0.1.0"

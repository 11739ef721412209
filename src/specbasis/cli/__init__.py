"""The ``specbasis`` command line (``specbasis --help``; ``python -m specbasis.cli``)."""

from .common import parse_band, parse_indices, refuse_overwriting_inputs
from .main import build_parser, main

__all__ = ["build_parser", "main", "parse_band", "parse_indices", "refuse_overwriting_inputs"]

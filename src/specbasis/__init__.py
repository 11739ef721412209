"""specbasis: structural dynamic identification by spectral basis theory.

Fabunmi, J. A., "Spectral Basis Theory for the Identification of Structural
Dynamic Systems", AIAA Journal 26(1), 1988.
"""

from . import examples
from .basis import SpectralBasis, estimate_noise_level, spectral_basis
from .condense import condense
from .data import ResponseData
from .errors import (
    EmptyDataError,
    MatrixPropertyError,
    NonFiniteError,
    NonUniqueWarning,
    NotPositiveDefiniteWarning,
    OvertruncationWarning,
    RedundantCoordinateError,
    ShapeError,
    SingularPartitionError,
    SpecbasisError,
    ZeroFrequencyError,
)
from .identify import identify_complex_stiffness, identify_damping, identify_mass
from .noise import add_noise
from .system import System

__version__ = "0.1.0"

__all__ = [
    "EmptyDataError",
    "MatrixPropertyError",
    "NonFiniteError",
    "NonUniqueWarning",
    "NotPositiveDefiniteWarning",
    "OvertruncationWarning",
    "RedundantCoordinateError",
    "ResponseData",
    "ShapeError",
    "SingularPartitionError",
    "SpecbasisError",
    "SpectralBasis",
    "System",
    "ZeroFrequencyError",
    "add_noise",
    "condense",
    "estimate_noise_level",
    "examples",
    "identify_complex_stiffness",
    "identify_damping",
    "identify_mass",
    "spectral_basis",
]

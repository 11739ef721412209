"""specbasis: structural dynamic identification by spectral basis theory.

Fabunmi, J. A., "Spectral Basis Theory for the Identification of Structural
Dynamic Systems", AIAA Journal 26(1), 1988.
"""

from . import examples
from ._version import __version__ as __version__
from .banderror import BandError, band_frf_error
from .baselines import impedance_inversion, mck_least_squares
from .basis import SpectralBasis, estimate_noise_level, spectral_basis
from .condense import Condensation, condense
from .coordinates import fold_directions, resolve_coordinates
from .correlation import ModeCorrelation, correlate, correlate_shapes, mac, pair_modes
from .data import FRFData, ResponseData
from .eigen import UndampedModes
from .errors import (
    CoherentReferencesError,
    CoordinateNotRetainedError,
    DoubleHitWarning,
    EmptyDataError,
    FRFFileNotFoundError,
    FRFReadWarning,
    FRFWriteWarning,
    MatrixFileNotFoundError,
    MatrixPropertyError,
    MemoryBudgetError,
    NonFiniteError,
    NonUniqueWarning,
    NotPositiveDefiniteWarning,
    OvertruncationWarning,
    RedundantCoordinateError,
    ShapeError,
    SingularPartitionError,
    SpecbasisError,
    SpikeWarning,
    SuspectInputWarning,
    TimeFileNotFoundError,
    TimeReadWarning,
    UnobservedMotionWarning,
    ZeroFrequencyError,
)
from .frfestimate import FRFEstimate, average_frfs, estimate_frf, frf_from_spectra
from .identification import Identification
from .identify import identify_complex_stiffness, identify_damping, identify_mass
from .impacts import Impacts, find_impacts
from .io import read_frf, read_time, write_frf, write_time
from .modify import Modification, modified, predict_modification
from .noise import add_noise
from .selection import RankEstimate, estimate_rank, select_coordinates
from .spectra import Spectra, cross_spectra
from .system import System
from .timedata import TimeData
from .uncertainty import BootstrapResult, bootstrap, bootstrap_identify
from .uniqueness import UniquenessResult, uniqueness_study
from .validate import Validation, validate

__all__ = [
    "BandError",
    "BootstrapResult",
    "CoherentReferencesError",
    "Condensation",
    "CoordinateNotRetainedError",
    "DoubleHitWarning",
    "EmptyDataError",
    "FRFData",
    "FRFEstimate",
    "FRFFileNotFoundError",
    "FRFReadWarning",
    "FRFWriteWarning",
    "Identification",
    "Impacts",
    "MatrixFileNotFoundError",
    "MatrixPropertyError",
    "MemoryBudgetError",
    "ModeCorrelation",
    "Modification",
    "NonFiniteError",
    "NonUniqueWarning",
    "NotPositiveDefiniteWarning",
    "OvertruncationWarning",
    "RankEstimate",
    "RedundantCoordinateError",
    "ResponseData",
    "ShapeError",
    "SingularPartitionError",
    "SpecbasisError",
    "SpectralBasis",
    "Spectra",
    "SpikeWarning",
    "SuspectInputWarning",
    "System",
    "TimeData",
    "TimeFileNotFoundError",
    "TimeReadWarning",
    "UndampedModes",
    "UnobservedMotionWarning",
    "UniquenessResult",
    "Validation",
    "ZeroFrequencyError",
    "add_noise",
    "average_frfs",
    "band_frf_error",
    "bootstrap",
    "bootstrap_identify",
    "condense",
    "correlate",
    "correlate_shapes",
    "cross_spectra",
    "estimate_frf",
    "estimate_noise_level",
    "estimate_rank",
    "examples",
    "find_impacts",
    "fold_directions",
    "frf_from_spectra",
    "identify_complex_stiffness",
    "identify_damping",
    "identify_mass",
    "impedance_inversion",
    "mac",
    "mck_least_squares",
    "read_frf",
    "read_time",
    "modified",
    "pair_modes",
    "predict_modification",
    "resolve_coordinates",
    "select_coordinates",
    "spectral_basis",
    "uniqueness_study",
    "validate",
    "write_frf",
    "write_time",
]

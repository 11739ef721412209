"""Reading and writing model matrices, measured FRFs and time data in common file formats.

One module per format (:mod:`~specbasis.io.mtx`, :mod:`~specbasis.io.npy`,
:mod:`~specbasis.io.mat`, :mod:`~specbasis.io.csv`) behind one dispatching API in
:mod:`~specbasis.io.matrix`; the file's suffix picks the format.
"""

from .matrix import MATRIX_FORMATS, read_matrix, read_matrix_labels, write_matrix

__all__ = ["MATRIX_FORMATS", "read_matrix", "read_matrix_labels", "write_matrix"]

# Measured FRFs (UFF dataset 58/58b, .npz): :mod:`~specbasis.io.frf`.
from .frf import (  # noqa: E402
    FRF_FORMATS,
    FRFData,
    FRFFileNotFoundError,
    FRFReadWarning,
    read_frf,
    write_frf,
)

__all__ += [
    "FRF_FORMATS", "FRFData", "FRFFileNotFoundError", "FRFReadWarning", "read_frf", "write_frf",
]

# Time records from the test rig (UFF 58 function type 1, .npz/.npy/.csv, TDMS): :mod:`.time`.
from .time import (  # noqa: E402
    TIME_FORMATS,
    TimeData,
    TimeFileNotFoundError,
    TimeReadWarning,
    read_time,
    write_time,
)

__all__ += [
    "TIME_FORMATS", "TimeData", "TimeFileNotFoundError", "TimeReadWarning", "read_time",
    "write_time",
]

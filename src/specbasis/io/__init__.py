"""Reading and writing model matrices (mass, stiffness, damping) in common file formats.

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

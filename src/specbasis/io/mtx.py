"""Matrix Market ``.mtx`` files, through :func:`scipy.io.mmread` / :func:`scipy.io.mmwrite`.

A ``coordinate`` file is read as a sparse CSR matrix, an ``array`` file as a dense
one; writing keeps the kind of the input. scipy picks symmetric (or hermitian,
skew-symmetric) storage when the matrix is exactly so, which halves the file and
reads back to the same matrix. Values are written in the shortest form that
reads back to the same float64, so they round-trip exactly — except that scipy's
reader (fast_matrix_market, scipy 1.17) turns a stored ``-0`` into ``+0``, equal
but without the sign bit. The format has no names and no labels.

Use :func:`specbasis.io.read_matrix` / :func:`~specbasis.io.write_matrix`; the
functions here assume validated input and write to the path given, not atomically.
"""

from __future__ import annotations

import scipy.io as sio

from ._common import MatrixFormat


def read_mtx(path, name=None):
    """Read a Matrix Market file.

    Returns
    -------
    A : ndarray or scipy.sparse array, shape (m, n)
        The stored matrix, unvalidated (sparse for a ``coordinate`` file).
    labels : None
    key : None
    """
    return sio.mmread(str(path)), None, None


def read_mtx_labels(path):
    """Matrix Market files carry no labels: always None."""
    return None


def write_mtx(path, A, name=None, labels=None):
    """Write ``A`` (m, n), dense (``array``) or sparse (``coordinate``), to ``path``.

    ``path`` must end in ``.mtx``, else scipy appends that suffix.
    """
    sio.mmwrite(str(path), A, comment=" written by specbasis")


FORMATS = (
    MatrixFormat(
        ".mtx", "Matrix Market (dense array or sparse coordinate, no labels)",
        read_mtx, read_mtx_labels, write_mtx, named=False, labels=False, sparse=True,
    ),
)

"""ANSYS MAPDL ``.full`` files (the assembled K and M), through ``ansys-mapdl-reader``.

The binary ``.full`` format is read by the optional package ``ansys-mapdl-reader``
(``pip install specbasis[ansys]``); it is imported only when such a file is read.
The file holds the stiffness ``"K"`` and mass ``"M"``; name one with ``name=``
(``model.full:K`` on the command line).

The reader returns the upper triangle of a symmetric model, mirrored here, and
keeps the rows and columns of constrained degrees of freedom as zeros; they are
dropped here, as ANSYS drops them from the equations. Degrees of freedom are
labelled ``"node:+X"`` .. ``"node:+RZ"`` from the reader's index 0..5, ANSYS's
order UX, UY, UZ, ROTX, ROTY, ROTZ.
"""

from __future__ import annotations

import numpy as np

from ..errors import SpecbasisError
from ._common import MatrixFormat, fe_keys, fe_labels, quoted, select_name

__all__ = ["read_full", "read_full_labels"]

NAMES = ("K", "M")


def _reader():
    try:
        from ansys.mapdl import reader
    except ImportError as exc:
        raise SpecbasisError(
            f"path: ANSYS .full files need the optional package ansys-mapdl-reader "
            f"(pip install 'specbasis[ansys]'); it cannot be imported ({exc})"
        ) from None
    return reader


def read_full(path, name=None):
    """Read the stiffness (``"K"``) or mass (``"M"``) matrix of an ANSYS ``.full`` file.

    Returns
    -------
    A : scipy.sparse.csr_array, shape (n, n)
        float64, symmetric (mirrored from the stored triangle) unless the
        file says the model is unsymmetric; free degrees of freedom only,
        sorted by node and direction.
    labels : list of str
        ``"node:+X"`` .. ``"node:+RZ"``, one per free degree of freedom.
    key : str
        ``"K"`` or ``"M"``.

    Raises
    ------
    SpecbasisError
        ansys-mapdl-reader missing; ``name`` not ``"K"``/``"M"`` or missing with
        both present; the file lacks that matrix; a degree of freedom beyond
        ROTZ (the reader's index 6 and up: temperature, pressure, ...).
    """
    import scipy.sparse as sp

    key = select_name(NAMES, None if name is None else name.upper(), path, "matrix name")
    reader = _reader()
    full = reader.read_binary(str(path))
    if not hasattr(full, "load_km"):
        raise SpecbasisError(f"path: {quoted(path)} is an ANSYS result file, not a .full file")
    # sort=False: the reader's sort folds every entry into the upper triangle, which
    # would corrupt an unsymmetric model; the order is made here, by node and direction.
    dof_ref, K, M = full.load_km(as_sparse=True, sort=False)
    A = K if key == "K" else M
    if A is None:
        what = "stiffness" if key == "K" else "mass"
        raise SpecbasisError(f"path: {quoted(path)} holds no {what} matrix ({key})")
    dof_ref = np.asarray(dof_ref, dtype=np.int64).reshape(-1, 2)
    bad = np.flatnonzero((dof_ref[:, 1] > 5) | (dof_ref[:, 1] < 0))
    if bad.size:
        k = int(bad[0])
        raise SpecbasisError(
            f"path: {quoted(path)}: node {int(dof_ref[k, 0])} has degree of freedom index "
            f"{int(dof_ref[k, 1])}; only UX, UY, UZ, ROTX, ROTY, ROTZ (0..5) map to labels"
        )
    A = sp.csr_array(A)
    if A.shape != (len(dof_ref),) * 2:
        raise SpecbasisError(f"path: {quoted(path)}: {key} is {A.shape} for "
                             f"{len(dof_ref)} degrees of freedom; the file is damaged")
    if sp.tril(A, k=-1).nnz == 0:  # a symmetric model stores one triangle
        A = sp.csr_array(A + sp.triu(A, k=1).T)
    keys = fe_keys(dof_ref[:, 0], dof_ref[:, 1] + 1)
    const = np.asarray(full.const, dtype=np.int64).reshape(-1, 2)
    free = np.flatnonzero(~np.isin(keys, fe_keys(const[:, 0], const[:, 1] + 1)))
    free = free[np.argsort(keys[free], kind="stable")]
    return sp.csr_array(A[free][:, free]), fe_labels(keys[free]), key


def read_full_labels(path, name=None):
    """The labels of the free degrees of freedom (as :func:`read_full`)."""
    return read_full(path, name)[1]


FORMATS = (
    MatrixFormat(
        ".full", "ANSYS MAPDL .full (K and M, labelled node:dof, sparse; needs "
        "ansys-mapdl-reader)", read_full, read_full_labels, None,
        named=True, labels=True, sparse=True,
    ),
)

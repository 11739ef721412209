"""Type aliases of the public signatures (for type checkers; nothing here runs numerics)."""

from __future__ import annotations

import os
from typing import TypeAlias

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

#: A file path: ``str`` or any ``os.PathLike``.
PathLike: TypeAlias = str | os.PathLike[str]
#: A model matrix: anything :func:`numpy.asarray` takes, or a ``scipy.sparse`` array/matrix.
MatrixLike: TypeAlias = ArrayLike | sp.sparray | sp.spmatrix
#: A random generator or its seed, as :func:`numpy.random.default_rng` takes.
SeedLike: TypeAlias = int | np.random.Generator | np.random.SeedSequence | None

__all__ = ["ArrayLike", "MatrixLike", "PathLike", "SeedLike"]

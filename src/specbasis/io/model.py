"""A model (M, K, optional C, D and retained coordinates) in one ``.npz`` file.

Layout: arrays ``M``, ``K`` and, when present, ``C``, ``D`` (dense, real),
``retained`` (int, the coordinates of a larger model a condensed model
keeps), ``labels`` (str, one per coordinate) and ``info`` (a JSON string of
diagnostics). No pickles: everything is
a plain NumPy array, read with ``allow_pickle=False``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

from .._atomic import atomic_path
from ..errors import MatrixFileNotFoundError, SpecbasisError
from ..system import System
from ._common import check_npy_claims, quoted

__all__ = ["read_model", "read_model_labels", "write_model"]

_MATRICES = ("M", "K", "C", "D")


def write_model(path, system: System, info: dict | None = None, labels=None) -> Path:
    """Write ``system`` to a ``.npz`` model file, atomically.

    Parameters
    ----------
    path : path-like
        Target file; must end in ``.npz``.
    system : System
        Dense model (a condensed or identified one); sparse FE models are
        written matrix by matrix with :func:`specbasis.io.write_matrix`.
    info : dict, optional
        JSON-serialisable diagnostics stored beside the matrices.
    labels : sequence of str, optional
        One label per coordinate of ``system`` (``"12:+Z"``), read back by
        :func:`read_model_labels`.

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    if path.suffix.lower() != ".npz":
        raise SpecbasisError(f"path: a model file must end in .npz, got {quoted(path)}")
    arrays: dict[str, Any] = {}
    for name in _MATRICES:
        A = getattr(system, name)
        if A is None:
            continue
        if sp.issparse(A):
            raise SpecbasisError(
                f"system.{name}: is sparse; write large sparse models matrix by matrix with "
                "specbasis.io.write_matrix (.mtx or .npz)"
            )
        arrays[name] = np.asarray(A)
    if system.retained is not None:
        arrays["retained"] = np.asarray(system.retained, dtype=np.int64)
    if info is not None:
        arrays["info"] = np.array(json.dumps(info, default=_jsonable))
    if labels is not None:
        labels = [str(x) for x in labels]
        if len(labels) != system.n or len(set(labels)) != len(labels):
            raise SpecbasisError(
                f"labels: expected {system.n} distinct labels, one per coordinate, got "
                f"{len(labels)} ({len(set(labels))} distinct)"
            )
        arrays["labels"] = np.array(labels, dtype=np.str_)
    with atomic_path(path) as tmp:
        np.savez(tmp, **arrays)
    return path


def _arrays(path, keys=None) -> dict:
    """The arrays of a model file (only ``keys`` of them, if given), after its checks.

    An ``.npz`` is read lazily, array by array, so asking for a few keys does not
    read the matrices.
    """
    path = Path(path)
    if not path.is_file():
        raise MatrixFileNotFoundError(f"path: no such model file {quoted(path)}")
    try:
        check_npy_claims(path)
        loaded = np.load(path, allow_pickle=False)
        if not isinstance(loaded, np.lib.npyio.NpzFile):
            raise SpecbasisError(
                f"path: {quoted(path)} holds a single array, not a model archive (.npz with "
                "M and K)"
            )
        with loaded as archive:
            missing = [k for k in ("M", "K") if k not in archive.files]
            if missing:
                raise SpecbasisError(
                    f"path: {quoted(path)} lacks {missing}; a model file holds at least M and "
                    f"K (it holds {sorted(archive.files)})"
                )
            wanted = archive.files if keys is None else [k for k in keys if k in archive.files]
            return {k: archive[k] for k in wanted}
    except SpecbasisError:
        raise
    except Exception as exc:  # numpy/zlib raise many classes on a damaged archive
        raise SpecbasisError(
            f"path: {quoted(path)} is not a readable .npz model ({type(exc).__name__}: {exc})"
        ) from None


def read_model(path, with_info: bool = False):
    """Read a model file written by :func:`write_model`.

    Returns
    -------
    System, or (System, dict or None) with ``with_info=True``.
    """
    arrays = _arrays(path)
    retained = arrays.get("retained")
    system = System(
        arrays["M"], arrays["K"], C=arrays.get("C"), D=arrays.get("D"),
        retained=None if retained is None else retained.tolist(),
    )
    if not with_info:
        return system
    info = json.loads(str(arrays["info"])) if "info" in arrays else None
    return system, info


def read_model_labels(path) -> list[str] | None:
    """The coordinate labels a model file carries (None when it has none).

    Reads only the labels, not the matrices.

    Raises
    ------
    SpecbasisError
        As :func:`read_model`, for the file.
    """
    labels = _arrays(path, ("labels",)).get("labels")
    if labels is None:
        return None
    if labels.dtype.kind != "U" or labels.ndim != 1:
        raise SpecbasisError(f"path: {quoted(Path(path))} has labels that are not strings")
    return labels.tolist()


def _jsonable(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")

"""Small helpers several test modules share (imported as ``helpers``: pytest puts tests/ on
the path)."""

from __future__ import annotations

import numpy as np

from specbasis import ResponseData

#: A band holding every mode of ``examples.random_system`` (natural frequencies in 0.5-5).
OMEGA = np.linspace(0.2, 7.0, 400)


def rel(a, b) -> float:
    """Relative Frobenius error of ``a`` against the truth ``b``."""
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def frf_data(system, omega=OMEGA, inputs=None):
    """ResponseData of the receptance, all inputs (square FRF) or the given ones."""
    H = system.frf(omega)
    if inputs is None:
        return ResponseData.from_frf(H, omega)
    return ResponseData.from_frf(H[:, :, inputs], omega, inputs=inputs)

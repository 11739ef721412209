"""Example models: lumped chains, the paper's 3-mass system, random test systems,
and finite-element beams and planar frames (:func:`clamped_beam`, :func:`grid_frame`).

Constants of the paper's numerical example (Fabunmi 1988):

``FABUNMI_BAND``
    Frequency band of interest, ``(0.1, 3.0)`` rad/s.
``FABUNMI_N_FREQ``
    Number of frequency lines, 100.
``FABUNMI_NOISE``
    Measurement error level, 0.05 (errors up to 5 % of each value; see
    :func:`specbasis.add_noise`).
``FABUNMI_PAIRS``
    The six distinct mobilities Y11, Y22, Y33, Y12, Y13, Y23 as zero-based
    (response, force) coordinate pairs.

Lumped models live in :mod:`.lumped`, finite-element ones in :mod:`.fe`; every
name is importable from ``specbasis.examples``.
"""

from .fe import (
    BEAM_ENDS,
    GRID_SUPPORTS,
    beam_node_positions,
    beam_translations,
    clamped_beam,
    grid_frame,
    grid_frame_dof,
)
from .lumped import (
    FABUNMI_BAND,
    FABUNMI_N_FREQ,
    FABUNMI_NOISE,
    FABUNMI_PAIRS,
    chain,
    fabunmi_1988,
    fabunmi_1988_omega,
    random_system,
)

__all__ = [
    "BEAM_ENDS",
    "FABUNMI_BAND",
    "FABUNMI_NOISE",
    "FABUNMI_N_FREQ",
    "FABUNMI_PAIRS",
    "GRID_SUPPORTS",
    "beam_node_positions",
    "beam_translations",
    "chain",
    "clamped_beam",
    "fabunmi_1988",
    "fabunmi_1988_omega",
    "grid_frame",
    "grid_frame_dof",
    "random_system",
]

"""Finite-element models: Euler–Bernoulli beams and planar grid frames, dense or sparse.

:func:`clamped_beam` (cantilever, clamped–clamped or free–free) with
:func:`beam_translations` and :func:`beam_node_positions`; :func:`grid_frame`
(a planar frame of beam-column members, free or clamped along one edge, to
10^5 degrees of freedom and more) with :func:`grid_frame_dof`.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .._validate import choice as _choice
from .._validate import integer
from ..errors import SpecbasisError
from ..system import System

__all__ = [
    "BEAM_ENDS",
    "GRID_SUPPORTS",
    "beam_node_positions",
    "beam_translations",
    "clamped_beam",
    "grid_frame",
    "grid_frame_dof",
]

BEAM_ENDS = ("clamped-free", "clamped-clamped", "free-free")
GRID_SUPPORTS = ("free", "clamped-edge")
_GRID_COMPONENTS = {"u": 0, "v": 1, "theta": 2}

# Largest order returned dense by the finite-element builders: two dense (10^4, 10^4) matrices
# already take 1.6 GB, and densifying a 10^5-DOF model would need 160 GB and crash the process.
_MAX_DENSE_FE = 10_000


def clamped_beam(
    n_elements: int = 20,
    length: float = 1.0,
    EI: float = 1.0,
    rho_A: float = 1.0,
    ends: str = "clamped-free",
    sparse: bool = False,
) -> System:
    """Planar Euler-Bernoulli beam of Hermite cubic finite elements.

    ``n_elements`` equal elements of length ``h = length / n_elements`` join
    nodes ``0 .. n_elements`` at ``x = k h``. Each node carries the
    transverse displacement ``w`` and the rotation ``theta = dw/dx``; the
    element matrices are the exact stiffness and the consistent mass of
    cubic Hermite interpolation (see Notes). The DOFs of clamped nodes are
    removed. The model is undamped (``C = D = None``).

    Parameters
    ----------
    n_elements : int
        Number of elements, >= 1 (>= 2 for ``"clamped-clamped"``, which
        otherwise has no free DOF).
    length : float
        Beam length ``L`` (m), > 0.
    EI : float
        Bending stiffness (N m^2), > 0.
    rho_A : float
        Mass per unit length (kg/m), > 0.
    ends : {"clamped-free", "clamped-clamped", "free-free"}
        Boundary conditions: a cantilever clamped at ``x = 0`` (default),
        clamped at both ends, or free at both ends (two rigid-body modes, a
        singular ``K``, as in a free-free modal test).
    sparse : bool
        Return CSR matrices (``scipy.sparse.csr_array``) instead of dense
        arrays.

    Returns
    -------
    System
        Order ``n = 2 n_elements`` (cantilever), ``2 n_elements - 2``
        (clamped-clamped) or ``2 n_elements + 2`` (free-free). DOF ordering:
        the remaining nodes in order along the beam, ``[w, theta]`` per node,
        so DOF ``2 k`` is the translation and ``2 k + 1`` the rotation of
        the ``k``-th remaining node (:func:`beam_translations`,
        :func:`beam_node_positions`). Units: ``w`` in m, ``theta`` in rad.

    Raises
    ------
    SpecbasisError
        ``n_elements`` is not a large enough integer, a property is not a
        finite positive number, ``ends`` is unknown, or a dense model of more
        than 10 000 DOFs is asked for (use ``sparse=True``).

    Notes
    -----
    The element matrices, for DOFs ``[w1, theta1, w2, theta2]``, are

    .. math::

        K_e = \\frac{EI}{h^3}\\begin{pmatrix} 12 & 6h & -12 & 6h \\\\
        6h & 4h^2 & -6h & 2h^2 \\\\ -12 & -6h & 12 & -6h \\\\
        6h & 2h^2 & -6h & 4h^2 \\end{pmatrix},\\quad
        M_e = \\frac{\\rho A\\, h}{420}\\begin{pmatrix} 156 & 22h & 54 & -13h \\\\
        22h & 4h^2 & 13h & -3h^2 \\\\ 54 & 13h & 156 & -22h \\\\
        -13h & -3h^2 & -22h & 4h^2 \\end{pmatrix}.

    The natural frequencies converge to the continuum values as ``h^4``

    .. math::

        \\omega_n = (\\beta_n L)^2 \\sqrt{EI / (\\rho A L^4)},

    with ``beta_n L`` = 1.875104, 4.694091, 7.854757, 10.995541 for the
    cantilever (roots of ``cos(bL) cosh(bL) = -1``) and 4.730041, 7.853205,
    10.995608, 14.137165 for the clamped-clamped beam (roots of
    ``cos(bL) cosh(bL) = 1``), which are also the elastic modes of the
    free-free beam. With 40 elements the first four agree to within 1.1e-5
    relative (FE frequencies are upper bounds). Static nodal deflections under nodal loads are exact
    (e.g. the cantilever tip deflection ``P L^3 / (3 EI)``).

    Examples
    --------
    >>> wn = clamped_beam(40).natural_frequencies()
    >>> round(float(wn[0]), 4), round(1.875104**2, 4)
    (3.516, 3.516)
    """
    ends = _choice("ends", ends, BEAM_ENDS)
    n_el = _count("n_elements", n_elements, 2 if ends == "clamped-clamped" else 1, ends=ends)
    L = _positive("length", length)
    EI = _positive("EI", EI)
    rho_A = _positive("rho_A", rho_A)
    sparse = _flag("sparse", sparse)
    nodes = _beam_nodes(n_el, ends)
    n = 2 * nodes.size
    _dense_size_ok(n, sparse)

    Ke, Me = _beam_element(L / n_el, EI, rho_A)
    # Element e joins nodes e and e + 1: global DOFs [w_e, theta_e, w_e+1, theta_e+1].
    dofs = 2 * np.arange(n_el)[:, None] + np.arange(4)[None, :]
    keep = np.full(2 * (n_el + 1), -1, dtype=np.int64)
    keep[(2 * nodes[:, None] + np.arange(2)).ravel()] = np.arange(n)
    K, M = _assemble_fe([(dofs, Ke, Me)], keep, n)
    if not sparse:
        K, M = K.toarray(), M.toarray()
    return System(M, K)


def beam_translations(n_elements: int = 20, ends: str = "clamped-free") -> np.ndarray:
    """Indices of the translational DOFs ``w`` of :func:`clamped_beam`.

    Parameters
    ----------
    n_elements : int
        Number of elements, as in :func:`clamped_beam`.
    ends : {"clamped-free", "clamped-clamped", "free-free"}
        Boundary conditions, as in :func:`clamped_beam`.

    Returns
    -------
    numpy.ndarray of int, shape (n_nodes,)
        ``2 k`` for the ``k``-th remaining node along the beam, so that
        ``[beam_translations(...)[-1]]`` is the tip of a cantilever. Use it to
        choose the retained (measured) translational coordinates.
    """
    ends = _choice("ends", ends, BEAM_ENDS)
    n_el = _count("n_elements", n_elements, 2 if ends == "clamped-clamped" else 1, ends=ends)
    return 2 * np.arange(_beam_nodes(n_el, ends).size)


def beam_node_positions(
    n_elements: int = 20, length: float = 1.0, ends: str = "clamped-free"
) -> np.ndarray:
    """Positions along the beam of the nodes kept by :func:`clamped_beam`.

    Parameters
    ----------
    n_elements, length, ends
        As in :func:`clamped_beam`.

    Returns
    -------
    numpy.ndarray, shape (n_nodes,)
        ``x`` (m) of each remaining node, in the order of
        :func:`beam_translations` (cantilever: ``h, 2h, ..., L``).
    """
    ends = _choice("ends", ends, BEAM_ENDS)
    n_el = _count("n_elements", n_elements, 2 if ends == "clamped-clamped" else 1, ends=ends)
    L = _positive("length", length)
    return _beam_nodes(n_el, ends) * (L / n_el)


def grid_frame(
    nx: int,
    ny: int,
    spacing: float = 1.0,
    EA: float = 1.0e4,
    EI: float = 1.0e2,
    rho_A: float = 1.0,
    support: str = "free",
    sparse: bool = True,
) -> System:
    """Planar frame of Euler-Bernoulli members along the lines of a grid.

    The nodes sit at ``(x, y) = (i, j) * spacing`` for ``i = 0 .. nx - 1``
    and ``j = 0 .. ny - 1``; a member joins every pair of horizontally or
    vertically adjacent nodes, rigidly connected at the joints. This is a
    plate-like sparse model (in-plane) whose size scales to 10^6 DOFs:
    ``nx = ny = 185`` gives 102 675 DOFs.

    Parameters
    ----------
    nx, ny : int
        Number of nodes along ``x`` and ``y``, >= 1, with at least two nodes
        in all (``nx * ny >= 2``); ``nx >= 2`` for ``"clamped-edge"``.
    spacing : float
        Member length (m), > 0.
    EA : float
        Axial stiffness (N), > 0. Default 1e4.
    EI : float
        In-plane bending stiffness (N m^2), > 0. Default 1e2: with ``EA`` it
        is a section of radius of gyration ``sqrt(EI / EA) = 0.1 m``.
    rho_A : float
        Mass per unit length (kg/m), > 0. Default 1.
    support : {"free", "clamped-edge"}
        ``"free"``: free-free, with three rigid-body modes (``u`` and ``v``
        translation, in-plane rotation) and a singular ``K``, the common case
        in modal testing. ``"clamped-edge"``: every DOF of the nodes on the
        left edge ``x = 0`` (``i = 0``) is removed; ``K`` is then positive
        definite.
    sparse : bool
        Return CSR matrices (default) or dense arrays (refused above 10 000
        DOFs).

    Returns
    -------
    System
        Undamped model of order ``3 nx ny`` (free) or ``3 (nx - 1) ny``
        (clamped-edge). DOF ordering: nodes column by column, ``j`` fastest,
        ``[u, v, theta]`` per node: the DOF of node ``(i, j)`` is
        ``3 (i ny + j) + c`` (free) or ``3 ((i - 1) ny + j) + c``
        (clamped-edge), with ``c = 0, 1, 2`` for ``u`` (x displacement, m),
        ``v`` (y displacement, m) and ``theta`` (counter-clockwise rotation,
        rad); see :func:`grid_frame_dof`. The half-bandwidth is about
        ``3 ny`` DOFs, so pass the shorter side as ``ny``. A row of ``K`` or
        ``M`` holds at most 11 non-zeros (9 at interior nodes, where the
        couplings of the collinear members on either side cancel exactly).

    Raises
    ------
    SpecbasisError
        A size is not a valid integer, a property is not a finite positive
        number, ``support`` is unknown, or a dense model of more than 10 000
        DOFs is asked for.

    Notes
    -----
    Each member has the local DOFs ``[u1, v1, theta1, u2, v2, theta2]``
    (axial, transverse, rotation at both ends): an axial bar
    (``EA / h [[1, -1], [-1, 1]]``, consistent mass
    ``rho_A h / 6 [[2, 1], [1, 2]]``) plus the Hermite bending element of
    :func:`clamped_beam`, with no axial-bending coupling. Horizontal members
    are already in global axes; vertical members (local ``x`` along global
    ``y``) are rotated by ``T^T K_e T``, ``T = diag(R, R)``,
    ``R = [[c, s, 0], [-s, c, 0], [0, 0, 1]]``, ``c = 0``, ``s = 1``. The
    consistent mass reproduces rigid-body motion exactly, so a rigid
    translation ``r`` gives ``r^T M r`` = the total member mass
    ``rho_A * spacing * (number of members)``. Rotary inertia and shear
    deformation are neglected.

    With the defaults (and spacing 1) a single member's first clamped-clamped bending
    frequency is ``4.730^2 sqrt(EI / rho_A) = 224`` rad/s and its first
    axial one ``pi sqrt(EA / rho_A) = 314`` rad/s; the global (racking and
    bending) modes of the grid lie below. The first elastic natural
    frequencies (rad/s) are

    ============ ============================ ============================
    grid         ``support="free"``           ``support="clamped-edge"``
    ============ ============================ ============================
    10 x 10      7.43, 11.10, 11.10, 16.73    2.79, 8.48, 12.28, 13.80
    20 x 20      3.58, 5.26, 5.26, 7.84       1.30, 3.91, 5.84, 6.46
    ============ ============================ ============================

    and fall roughly as ``1 / nx`` for larger grids.
    Assembly is vectorised (COO triplets summed into CSR, no loop over
    members): ``grid_frame(185, 185)`` builds in about 0.3 s, and
    ``grid_frame(578, 578)`` (1.0e6 DOFs) in about 5 s with a peak memory of
    about 1 GB.
    """
    nx = _count("nx", nx, 1)
    ny = _count("ny", ny, 1)
    support = _choice("support", support, GRID_SUPPORTS)
    _grid_shape_ok(nx, ny, support)
    h = _positive("spacing", spacing)
    EA = _positive("EA", EA)
    EI = _positive("EI", EI)
    rho_A = _positive("rho_A", rho_A)
    sparse = _flag("sparse", sparse)
    n_full = 3 * nx * ny
    removed = 3 * ny if support == "clamped-edge" else 0
    n = n_full - removed
    _dense_size_ok(n, sparse)

    Kh, Mh = _frame_element(h, EA, EI, rho_A)
    # Vertical members: local x along global y, so local (u, v) = (v_global, -u_global).
    R = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    T = np.kron(np.eye(2), R)
    Kv, Mv = T.T @ Kh @ T, T.T @ Mh @ T

    idx: type[np.signedinteger] = np.int32 if n_full < np.iinfo(np.int32).max else np.int64
    node = np.arange(nx * ny, dtype=idx).reshape(nx, ny)  # node(i, j) = i ny + j
    comp = np.arange(3, dtype=idx)
    groups = []
    for first, second, Ke, Me in (
        (node[:-1, :], node[1:, :], Kh, Mh),  # (i, j) - (i + 1, j)
        (node[:, :-1], node[:, 1:], Kv, Mv),  # (i, j) - (i, j + 1)
    ):
        if first.size == 0:
            continue
        dofs = np.concatenate(
            [3 * first.reshape(-1, 1) + comp, 3 * second.reshape(-1, 1) + comp], axis=1
        )
        groups.append((dofs, Ke, Me))
    # Removing the clamped DOFs shifts the numbering down by one node column (3 ny DOFs).
    keep = np.arange(n_full, dtype=idx) - removed
    keep[:removed] = -1
    K, M = _assemble_fe(groups, keep, n)
    if not sparse:
        K, M = K.toarray(), M.toarray()
    return System(M, K)


def grid_frame_dof(nx: int, ny: int, i: int, j: int, component: str, support: str = "free") -> int:
    """DOF index of one node's displacement or rotation in :func:`grid_frame`.

    Parameters
    ----------
    nx, ny : int
        Grid size, as in :func:`grid_frame`.
    i, j : int
        Node position: ``x = i * spacing`` (``0 <= i < nx``; ``i >= 1`` for
        ``"clamped-edge"``, whose ``i = 0`` nodes are removed) and
        ``y = j * spacing`` (``0 <= j < ny``).
    component : {"u", "v", "theta"}
        ``x`` displacement, ``y`` displacement or rotation.
    support : {"free", "clamped-edge"}
        As in :func:`grid_frame`.

    Returns
    -------
    int
        ``3 (i ny + j) + c`` (free) or ``3 ((i - 1) ny + j) + c``
        (clamped-edge), ``c = 0, 1, 2`` for ``"u"``, ``"v"``, ``"theta"``.

    Raises
    ------
    SpecbasisError
        Invalid grid size or ``support``, a node outside the grid or on the
        clamped edge, or an unknown ``component``.
    """
    nx = _count("nx", nx, 1)
    ny = _count("ny", ny, 1)
    support = _choice("support", support, GRID_SUPPORTS)
    _grid_shape_ok(nx, ny, support)
    first = 1 if support == "clamped-edge" else 0
    i = _index("i", i, first, nx, "clamped-edge nodes i = 0 are removed" if first else None)
    j = _index("j", j, 0, ny)
    c = _GRID_COMPONENTS[_choice("component", component, tuple(_GRID_COMPONENTS),
                                 "DOF component")]
    return 3 * ((i - first) * ny + j) + c


def _beam_nodes(n_el: int, ends: str) -> np.ndarray:
    first = 0 if ends == "free-free" else 1
    last = n_el - 1 if ends == "clamped-clamped" else n_el
    return np.arange(first, last + 1)


def _beam_element(h: float, EI: float, rho_A: float) -> tuple[np.ndarray, np.ndarray]:
    """Hermite cubic bending element, DOFs [w1, theta1, w2, theta2]."""
    K = (EI / h**3) * np.array(
        [
            [12.0, 6 * h, -12.0, 6 * h],
            [6 * h, 4 * h**2, -6 * h, 2 * h**2],
            [-12.0, -6 * h, 12.0, -6 * h],
            [6 * h, 2 * h**2, -6 * h, 4 * h**2],
        ]
    )
    M = (rho_A * h / 420.0) * np.array(
        [
            [156.0, 22 * h, 54.0, -13 * h],
            [22 * h, 4 * h**2, 13 * h, -3 * h**2],
            [54.0, 13 * h, 156.0, -22 * h],
            [-13 * h, -3 * h**2, -22 * h, 4 * h**2],
        ]
    )
    return K, M


def _frame_element(h: float, EA: float, EI: float, rho_A: float) -> tuple[np.ndarray, np.ndarray]:
    """Frame element in local axes, DOFs [u1, v1, theta1, u2, v2, theta2]."""
    K = np.zeros((6, 6))
    M = np.zeros((6, 6))
    axial = np.ix_([0, 3], [0, 3])
    bending = np.ix_([1, 2, 4, 5], [1, 2, 4, 5])
    K[axial] = (EA / h) * np.array([[1.0, -1.0], [-1.0, 1.0]])
    M[axial] = (rho_A * h / 6.0) * np.array([[2.0, 1.0], [1.0, 2.0]])
    K[bending], M[bending] = _beam_element(h, EI, rho_A)
    return K, M


def _assemble_fe(groups, keep: np.ndarray, n: int) -> tuple[sp.csr_array, sp.csr_array]:
    """Sum element matrices into CSR ``K`` and ``M`` of order ``n``.

    ``groups``: ``(dofs, Ke, Me)`` with ``dofs`` (n_el, m) the global DOFs of
    elements that share the (m, m) matrices ``Ke``, ``Me``. ``keep`` maps a
    global DOF to its index in the model, or -1 for a removed (clamped) one.
    """
    rows, cols, kdata, mdata = [], [], [], []
    for dofs, Ke, Me in groups:
        # Only the entries non-zero in either element matrix: a frame element has 20 of 36,
        # which saves memory and keeps structural zeros out of the sparse pattern.
        a, b = np.nonzero((Ke != 0) | (Me != 0))
        mapped = keep[dofs]
        r = mapped[:, a].ravel()
        c = mapped[:, b].ravel()
        # A removed DOF's row and column are dropped: that is what clamping it means.
        ok = (r >= 0) & (c >= 0)
        n_el = dofs.shape[0]
        rows.append(r[ok])
        cols.append(c[ok])
        kdata.append(np.tile(Ke[a, b], n_el)[ok])
        mdata.append(np.tile(Me[a, b], n_el)[ok])
    ij = (np.concatenate(rows), np.concatenate(cols))
    out = []
    for data in (kdata, mdata):
        # tocsr sums the duplicate (row, col) triplets: the assembly itself.
        A = sp.coo_array((np.concatenate(data), ij), shape=(n, n)).tocsr()
        # Exact cancellations (e.g. the theta-v coupling at an interior node of a straight
        # line of members) would otherwise stay as stored zeros.
        A.eliminate_zeros()
        out.append(A)
    return out[0], out[1]


def _count(name: str, value, minimum: int, ends: str | None = None) -> int:
    why = f" for ends={ends!r}" if ends is not None and minimum > 1 else ""
    return integer(name, value, minimum, expected=f"an integer >= {minimum}{why}")


def _positive(name: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SpecbasisError(f"{name}: expected a positive number, got {value!r}") from None
    if not np.isfinite(x) or x <= 0:
        raise SpecbasisError(f"{name}: must be a finite number > 0, got {value!r}")
    return x




def _flag(name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise SpecbasisError(f"{name}: expected True or False, got {value!r}")
    return bool(value)


def _index(name: str, value, low: int, high: int, why: str | None = None) -> int:
    note = f" ({why})" if why else ""
    return integer(name, value, low, high - 1,
                   expected=f"an integer node index in {low}..{high - 1}{note}")


def _grid_shape_ok(nx: int, ny: int, support: str) -> None:
    if nx * ny < 2:
        raise SpecbasisError(
            f"nx, ny: a {nx} x {ny} grid has no member; expected nx * ny >= 2 nodes"
        )
    if support == "clamped-edge" and nx < 2:
        raise SpecbasisError(
            f"nx: is {nx}, but support='clamped-edge' removes the nodes at i = 0, leaving "
            "no DOF; expected nx >= 2"
        )


def _dense_size_ok(n: int, sparse: bool) -> None:
    if not sparse and n > _MAX_DENSE_FE:
        raise SpecbasisError(
            f"sparse: is False but the model has n = {n} > {_MAX_DENSE_FE} DOFs; two dense "
            f"matrices would take {2 * 8 * n * n / 1e9:.1f} GB; pass sparse=True"
        )

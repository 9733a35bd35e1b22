"""The pavement's per-step outputs in C (``pavement_outputs.c``), called through ctypes.

:class:`PavementOutputsKernel` restates, for one
:class:`~fmus.pavement.model.PavementModel`, its :meth:`shapes_at`, :meth:`deflection`,
:meth:`strains` of :meth:`curvatures` and :meth:`first_off_plate`; the pavement unit uses
it when its step is compiled (``VRCOSIM_KERNEL=c``, :func:`fmus.kernel.pavement_kernel`),
and the fused monolithic step calls the same C functions, so both do the same float
operations. Element-wise terms keep numpy's order; the sums over modes are plain loops
(numpy's go through BLAS), so the results agree with numpy to rounding (<= 1e-12
relative, tests/test_pavement_outputs_kernel.py), not bit for bit.

The library is the one of :func:`fmus.kernel.load_library` (every ``fmus/kernel/*.c``);
this module only declares the argument types of its functions.
"""
from __future__ import annotations

import ctypes

import numpy as np

from ..pavement.model import Shapes

__all__ = ["PavementOutputsKernel", "Points"]

_P = ctypes.c_void_p
_L = ctypes.c_long


class _OutModel(ctypes.Structure):
    """Mirror of ``pav_out_model`` in pavement_outputs.h (same field order)."""

    _fields_ = [("NM", ctypes.c_long), ("NN", ctypes.c_long), ("alpha", _P), ("gamma", _P),
                ("L", ctypes.c_double), ("B", ctypes.c_double),
                ("z_bottom", ctypes.c_double * 2)]


def _declare(lib) -> None:
    """Set argtypes/restype of the output functions on ``lib`` (idempotent)."""
    lib.pav_shapes.restype = None
    lib.pav_shapes.argtypes = [_P, _L] + [_P] * 6
    lib.pav_deflection.restype = None
    lib.pav_deflection.argtypes = [_P, _L] + [_P] * 8
    lib.pav_strains.restype = None
    lib.pav_strains.argtypes = [_P, _L] + [_P] * 7
    lib.pav_first_off_plate.restype = ctypes.c_long
    lib.pav_first_off_plate.argtypes = [_P, _L, _P, _P]


class Points:
    """Preallocated mode shapes of ``n`` points and the output buffers that go with them.

    Attributes
    ----------
    n : int
        Number of points.
    shapes : Shapes
        ``sx`` (n, NM), ``dsx`` (n, NM), ``sy`` (n, NN) of the points last given to
        :meth:`PavementOutputsKernel.shapes` (overwritten by the next call).
    cy : ndarray, shape (n, NN)
        ``gamma cos(gamma y)``, 1/m.
    """

    def __init__(self, NM: int, NN: int, n: int):
        self.n = n
        self.shapes = Shapes(np.zeros((n, NM)), np.zeros((n, NM)), np.zeros((n, NN)))
        self.cy = np.zeros((n, NN))
        self.out = np.zeros((2, n))       # w, w_dot or eps1, eps2, copied out
        sx, dsx, sy = self.shapes
        self.sx_ptr, self.dsx_ptr, self.sy_ptr = sx.ctypes.data, dsx.ctypes.data, sy.ctypes.data
        self.cy_ptr = self.cy.ctypes.data
        self.out_ptr = self.out.ctypes.data
        self.out1_ptr = self.out_ptr + self.out[0].nbytes


class PavementOutputsKernel:
    """The C outputs of one :class:`~fmus.pavement.model.PavementModel` (numpy's twin).

    Parameters
    ----------
    model : PavementModel
        Gives ``alpha``, ``gamma`` (copied), ``L``, ``B`` and ``z_bottoms``.
    library : ctypes.CDLL
        From :func:`fmus.kernel.load_library`.

    Notes
    -----
    The array arguments are float64 and C-contiguous (checked the first time an array is
    seen; their addresses are then cached by identity, so the persistent arrays of a unit,
    its inputs and its state buffers, cost no look-up).
    """

    def __init__(self, model, library):
        p = model.p
        self.lib = library
        _declare(library)
        self.NM, self.NN = p.NM, p.NN
        self._alpha = np.ascontiguousarray(model.alpha, dtype=float)
        self._gamma = np.ascontiguousarray(model.gamma, dtype=float)
        s = self.struct = _OutModel()
        s.NM, s.NN = p.NM, p.NN
        s.alpha, s.gamma = self._alpha.ctypes.data, self._gamma.ctypes.data
        s.L, s.B = float(p.L), float(p.B)
        s.z_bottom[0], s.z_bottom[1] = (float(z) for z in model.z_bottoms)
        self._ptr = ctypes.addressof(s)
        self._addresses = {}
        self._zeros = {}

    def _address(self, array: np.ndarray, name: str) -> int:
        """The data address of ``array``, cached by identity (the array is kept alive)."""
        cached = self._addresses.get(id(array))
        if cached is not None and cached[0] is array:
            return cached[1]
        if not (isinstance(array, np.ndarray) and array.dtype == np.float64
                and array.flags.c_contiguous):
            raise ValueError(f"`{name}` must be a C-contiguous float64 array, got "
                             f"{type(array).__name__} {getattr(array, 'dtype', '')}")
        address = array.ctypes.data
        if len(self._addresses) > 64:
            self._addresses.clear()
        self._addresses[id(array)] = (array, address)
        return address

    def points(self, n: int) -> Points:
        """Return new buffers for ``n`` points (:class:`Points`)."""
        if n < 1:
            raise ValueError(f"`n` must be at least 1, got {n}")
        return Points(self.NM, self.NN, int(n))

    def shapes(self, points: Points, x: np.ndarray, y: np.ndarray) -> Shapes:
        """Fill ``points`` with the mode shapes at ``(x, y)`` (m, each (n,)); return its
        :class:`Shapes` (``PavementModel.shapes_at``; ``cy`` is filled too)."""
        if x.shape != (points.n,) or y.shape != (points.n,):
            raise ValueError(f"`x`, `y` must have shape ({points.n},), got {x.shape}, {y.shape}")
        self.lib.pav_shapes(self._ptr, points.n, self._address(x, "x"), self._address(y, "y"),
                            points.sx_ptr, points.dsx_ptr, points.sy_ptr, points.cy_ptr)
        return points.shapes

    def deflection(self, points: Points, U: np.ndarray, U_dot: np.ndarray,
                   vx: np.ndarray | None = None):
        """``PavementModel.deflection`` at ``points``: ``(w, w_dot)``, m and m/s, new
        arrays of shape (n,). ``U, U_dot`` (NM, NN); ``vx`` (n,) m/s, None for zeros."""
        if vx is None:
            vx = self._zeros.get(points.n)
            if vx is None:
                vx = self._zeros[points.n] = np.zeros(points.n)
        address = self._address
        self.lib.pav_deflection(self._ptr, points.n, address(U, "U"), address(U_dot, "U_dot"),
                                points.sx_ptr, points.dsx_ptr, points.sy_ptr,
                                address(vx, "vx"), points.out_ptr, points.out1_ptr)
        out = points.out.copy()
        return out[0], out[1]

    def strains(self, points: Points, U: np.ndarray):
        """``PavementModel.strains(curvatures(U, shapes, y))`` at ``points``: the largest
        principal strains (1) at the bottom of the topping and of the base course, new
        arrays of shape (n,)."""
        self.lib.pav_strains(self._ptr, points.n, self._address(U, "U"), points.sx_ptr,
                             points.dsx_ptr, points.sy_ptr, points.cy_ptr, points.out_ptr,
                             points.out1_ptr)
        out = points.out.copy()
        return out[0], out[1]

    def first_off_plate(self, x: np.ndarray, y: np.ndarray):
        """``PavementModel.first_off_plate``: index of the first point off the plate (NaN
        counts as off), or None if all are on it."""
        if x.shape != y.shape or x.ndim != 1:
            raise ValueError(f"`x`, `y` must have one equal shape (n,), got {x.shape}, {y.shape}")
        i = self.lib.pav_first_off_plate(self._ptr, x.shape[0], self._address(x, "x"),
                                         self._address(y, "y"))
        return None if i < 0 else int(i)

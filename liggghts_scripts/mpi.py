"""The few MPI collectives the Python side of a parallel LIGGGHTS run needs (ctypes to Open MPI).

Under ``mpirun -np N``, every rank runs the same scene script and LIGGGHTS splits the atoms
between them (``engine.Liggghts`` opens it on MPI_COMM_WORLD). Each rank sees its own atoms and
their ghosts; the rock bodies' atoms, their contacts and the obstacles of a replacement are
gathered to every rank (:meth:`Comm.allgather_rows`, rows sorted by a key column afterwards),
so every rank holds the same rock bodies and makes the same breakage decisions, in the same
order, and sends LIGGGHTS the same commands. Sums and minima go through :meth:`Comm.allreduce`.
No mpi4py: Open MPI's C entry points through ctypes, with its predefined handles
(``ompi_mpi_comm_world``, ``ompi_mpi_double``, ``ompi_mpi_int``, ``ompi_mpi_op_sum``,
``ompi_mpi_op_min``, ``ompi_mpi_op_max``). A single process needs none of it.
"""
from __future__ import annotations

import ctypes

import numpy as np

from .engine import mpi_rank_size

_LIB = "libmpi.so.40"


class Comm:
    """MPI_COMM_WORLD of this run (rank 0 of 1 when not under mpirun)."""

    def __init__(self):
        self.rank, self.size = mpi_rank_size()
        self._mpi = None
        if self.size > 1:
            lib = ctypes.CDLL(_LIB, mode=ctypes.RTLD_GLOBAL)
            h = {name: ctypes.addressof(ctypes.c_char.in_dll(lib, "ompi_mpi_" + name))
                 for name in ("comm_world", "double", "int", "op_sum", "op_min", "op_max")}
            vp = ctypes.c_void_p
            lib.MPI_Allgather.argtypes = [vp, ctypes.c_int, vp, vp, ctypes.c_int, vp, vp]
            lib.MPI_Allgatherv.argtypes = [vp, ctypes.c_int, vp, vp, vp, vp, vp, vp]
            lib.MPI_Allreduce.argtypes = [vp, vp, ctypes.c_int, vp, vp, vp]
            lib.MPI_Finalize.argtypes = []
            self._mpi, self._h = lib, h

    @property
    def parallel(self) -> bool:
        return self.size > 1

    def allgather_rows(self, a: np.ndarray) -> np.ndarray:
        """Every rank's rows of the float64 array ``a`` (k, ncol), stacked in rank order."""
        a = np.ascontiguousarray(a, dtype=np.float64)
        if not self.parallel:
            return a.copy()
        ncol = a.shape[1] if a.ndim == 2 else 1
        mine = np.array([a.size], dtype=np.int32)
        counts = np.zeros(self.size, dtype=np.int32)
        lib, h = self._mpi, self._h
        lib.MPI_Allgather(mine.ctypes.data, 1, h["int"], counts.ctypes.data, 1, h["int"], h["comm_world"])
        displs = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int32)
        out = np.zeros(int(counts.sum()), dtype=np.float64)
        lib.MPI_Allgatherv(a.ctypes.data if a.size else out.ctypes.data, int(a.size), h["double"],
                           out.ctypes.data, counts.ctypes.data, displs.ctypes.data, h["double"], h["comm_world"])
        return out.reshape(-1, ncol) if a.ndim == 2 else out

    def allreduce(self, values, op: str = "sum") -> np.ndarray:
        """Element-wise sum, min or max over the ranks of the float64 vector ``values``."""
        v = np.ascontiguousarray(np.atleast_1d(values), dtype=np.float64)
        if not self.parallel:
            return v.copy()
        out = np.zeros_like(v)
        self._mpi.MPI_Allreduce(v.ctypes.data, out.ctypes.data, int(v.size), self._h["double"], self._h["op_" + op],
                                self._h["comm_world"])
        return out

    def finalize(self) -> None:
        """MPI_Finalize (under mpirun only: its launcher reports a process that exits without it)."""
        if self.parallel and self._mpi is not None:
            self._mpi.MPI_Finalize()
            self._mpi = None


_WORLD = None


def world() -> Comm:
    global _WORLD
    if _WORLD is None:
        _WORLD = Comm()
    return _WORLD

"""LIGGGHTS through its C library (ctypes to ``libliggghts.so.3``, header ``liggghts/library.h``).

:class:`Liggghts` opens one instance with ``lammps_open_no_mpi`` (which calls ``MPI_Init`` itself
and runs on ``MPI_COMM_WORLD``: one process alone, or every rank of ``mpirun -np N python3 ...``),
sends commands one line at a time (each is also appended to the run's input record,
``in.liggghts``, so the run can be read as a LIGGGHTS input script) and gives numpy views of the
per-atom arrays (``lammps_extract_atom``: this process's local atoms first, ghosts after) and of
local compute arrays (``lammps_extract_compute`` style 2). ``lammps_gather_atoms`` is not used:
it needs consecutive atom ids, which deletion breaks.

LIGGGHTS' screen output goes to a file (:data:`SCREEN_FILE`): every ``run`` prints a thermo header
and a timing line, thousands of them when the scene steps one at a time, so the file is reduced
to its messages (:func:`condense_screen`) when the run ends. A LIGGGHTS error ends the process (its
``error->all`` calls ``exit``) with the message as the file's last ``ERROR`` line; the host records
the run as failed with it. ``-screen none`` is not used: LIGGGHTS 3.8 writes to the screen
pointer unchecked in places (``Region::reset_random``) and crashes without one; its log file is
off (the same text again).
"""
from __future__ import annotations

import ctypes
import os

import numpy as np

LIBRARY = os.environ.get("ROCKFRAG_LIGGGHTS_LIB", "libliggghts.so.3")
#: where LIGGGHTS' screen output goes (reduced to its messages at the end of a run)
SCREEN_FILE = "liggghts.screen"
_lib = None


def library():
    """The loaded library (once per process), with argument and result types declared."""
    global _lib
    if _lib is None:
        lib = ctypes.CDLL(LIBRARY, mode=ctypes.RTLD_GLOBAL)
        vp, cp = ctypes.c_void_p, ctypes.c_char_p
        lib.lammps_open_no_mpi.argtypes = [ctypes.c_int, ctypes.POINTER(cp), ctypes.POINTER(vp)]
        lib.lammps_close.argtypes = [vp]
        lib.lammps_command.argtypes = [vp, cp]
        lib.lammps_command.restype = cp
        lib.lammps_extract_atom.argtypes = [vp, cp]
        lib.lammps_extract_atom.restype = vp
        lib.lammps_extract_global.argtypes = [vp, cp]
        lib.lammps_extract_global.restype = vp
        lib.lammps_extract_compute.argtypes = [vp, cp, ctypes.c_int, ctypes.c_int]
        lib.lammps_extract_compute.restype = vp
        lib.lammps_get_natoms.argtypes = [vp]
        lib.lammps_get_natoms.restype = ctypes.c_int
        _lib = lib
    return _lib


def mpi_rank_size() -> tuple[int, int]:
    """(rank, size) of this process as the MPI launcher set them (OpenMPI, MPICH, Slurm); (0, 1) alone."""
    for r, s in (("OMPI_COMM_WORLD_RANK", "OMPI_COMM_WORLD_SIZE"), ("PMI_RANK", "PMI_SIZE"),
                 ("PMIX_RANK", "OMPI_COMM_WORLD_SIZE")):
        if r in os.environ and s in os.environ:
            return int(os.environ[r]), int(os.environ[s])
    return 0, 1


class Liggghts:
    """One LIGGGHTS instance. ``log``: LIGGGHTS's own log file (None: no file); ``record``: the
    file every command is appended to (None: not recorded)."""

    def __init__(self, screen: str | None = SCREEN_FILE, record: str | None = "in.liggghts", echo: bool = False):
        self.lib = library()
        self.rank, self.nprocs = mpi_rank_size()
        scr = screen if (screen and self.rank == 0) else "/dev/null"
        args = [b"liggghts", b"-log", b"none", b"-screen", scr.encode(), b"-echo", b"screen" if echo else b"none",
                b"-nocite"]
        self.screen = screen if self.rank == 0 else None
        argv = (ctypes.c_char_p * len(args))(*args)
        self.handle = ctypes.c_void_p()
        self.lib.lammps_open_no_mpi(len(args), argv, ctypes.byref(self.handle))
        self.record_path = record if self.rank == 0 else None
        if self.record_path:
            with open(self.record_path, "w") as fh:
                fh.write("# LIGGGHTS commands of this run, in the order rockfrag sent them (liggghts_scripts/)\n")
        self.n_commands = 0

    def command(self, line: str) -> None:
        """Send one command line."""
        self.lib.lammps_command(self.handle, line.encode())
        self.n_commands += 1
        if self.record_path and not line.startswith("run 1 pre no post no"):
            with open(self.record_path, "a") as fh:
                fh.write(line + "\n")

    def commands(self, text: str) -> None:
        """Send every non-empty line of ``text`` (``#`` lines are kept in the record only)."""
        for line in text.strip().splitlines():
            line = line.strip()
            if line and not line.startswith("#"):
                self.command(line)

    def run(self, n_steps: int, setup: bool = False) -> None:
        """Advance ``n_steps``; ``setup``: with LIGGGHTS's run set-up (needed after adding or deleting
        atoms or fixes), else ``pre no post no`` (no set-up, no statistics: the cheap way to step
        from Python)."""
        if n_steps < 1:
            return
        self.command(f"run {int(n_steps)}" if setup else f"run {int(n_steps)} pre no post no")

    # ------------------------------------------------------------------ globals
    def _global(self, name: str, ctype):
        p = self.lib.lammps_extract_global(self.handle, name.encode())
        if not p:
            raise KeyError(f"LIGGGHTS has no global {name!r}")
        return ctypes.cast(p, ctypes.POINTER(ctype))[0]

    @property
    def nlocal(self) -> int:
        return int(self._global("nlocal", ctypes.c_int))

    @property
    def nghost(self) -> int:
        return int(self._global("nghost", ctypes.c_int))

    @property
    def time_step(self) -> int:
        """The current step number (LIGGGHTS's ``ntimestep``, a 64-bit integer)."""
        return int(self._global("ntimestep", ctypes.c_int64))

    @property
    def dt_s(self) -> float:
        return float(self._global("dt", ctypes.c_double))

    def natoms(self) -> int:
        return int(self.lib.lammps_get_natoms(self.handle))

    # ------------------------------------------------------------------ per-atom arrays
    def atom(self, name: str, ncol: int | None = None, dtype=ctypes.c_double, n: int | None = None) -> np.ndarray:
        """A copy of the first ``n`` (default: the local atoms) rows of per-atom array ``name``
        (``x``, ``v``, ``omega``, ``f``, ``radius``, ``rmass``, ``id``, ``type``, ...)."""
        n = self.nlocal if n is None else int(n)
        p = self.lib.lammps_extract_atom(self.handle, name.encode())
        if not p:
            raise KeyError(f"LIGGGHTS has no per-atom array {name!r}")
        if n == 0:
            return np.zeros((0,) if ncol is None else (0, ncol), dtype=np.int32 if dtype is ctypes.c_int else float)
        if ncol is None:
            return np.ctypeslib.as_array(ctypes.cast(p, ctypes.POINTER(dtype)), shape=(n,)).copy()
        rows = ctypes.cast(p, ctypes.POINTER(ctypes.POINTER(dtype)))
        return np.ctypeslib.as_array(rows[0], shape=(n, ncol)).copy()

    def atom_view(self, name: str, ncol: int | None = None, n: int | None = None) -> np.ndarray:
        """A read-only view (no copy) of per-atom double array ``name``: valid until the next command."""
        n = self.nlocal if n is None else int(n)
        p = self.lib.lammps_extract_atom(self.handle, name.encode())
        if not p or n == 0:
            return np.zeros((0,) if ncol is None else (0, ncol))
        if ncol is None:
            a = np.ctypeslib.as_array(ctypes.cast(p, ctypes.POINTER(ctypes.c_double)), shape=(n,))
        else:
            rows = ctypes.cast(p, ctypes.POINTER(ctypes.POINTER(ctypes.c_double)))
            a = np.ctypeslib.as_array(rows[0], shape=(n, ncol))
        a.flags.writeable = False
        return a

    def compute_local(self, compute_id: str, ncol: int, n_rows: int) -> np.ndarray:
        """A copy of the local vector (``ncol`` 1) or array of compute ``compute_id`` (``n_rows`` rows:
        the caller knows them, e.g. the number of multisphere bodies)."""
        p = self.lib.lammps_extract_compute(self.handle, compute_id.encode(), 2, 1 if ncol == 1 else 2)
        if n_rows == 0:
            return np.zeros((0,) if ncol == 1 else (0, ncol))
        if not p:
            raise KeyError(f"LIGGGHTS has no local compute {compute_id!r}")
        if ncol == 1:
            return np.ctypeslib.as_array(ctypes.cast(p, ctypes.POINTER(ctypes.c_double)), shape=(n_rows,)).copy()
        rows = ctypes.cast(p, ctypes.POINTER(ctypes.POINTER(ctypes.c_double)))
        return np.ctypeslib.as_array(rows[0], shape=(n_rows, ncol)).copy()

    def close(self) -> None:
        if self.handle:
            self.lib.lammps_close(self.handle)
            self.handle = ctypes.c_void_p()


def condense_screen(path: str = SCREEN_FILE, out: str = "liggghts.log", keep_tail: int = 40) -> None:
    """Write LIGGGHTS' messages (ERROR, WARNING, INFO lines and the set-up text) and the last
    ``keep_tail`` lines of the screen file ``path`` to ``out``, and remove ``path``."""
    if not os.path.isfile(path):
        return
    kept, tail = [], []
    with open(path, errors="replace") as fh:
        for line in fh:
            if line.startswith(("ERROR", "WARNING", "INFO")) and (not kept or kept[-1] != line):
                kept.append(line)
            tail.append(line)
            if len(tail) > keep_tail:
                tail.pop(0)
    with open(out, "w") as fh:
        fh.write("# LIGGGHTS messages of this run (the thermo lines of each run command left out)\n")
        fh.writelines(kept)
        fh.write(f"# the last {len(tail)} lines of LIGGGHTS' output\n")
        fh.writelines(tail)
    os.remove(path)


def last_error(path: str = SCREEN_FILE) -> str | None:
    """The last ``ERROR`` line of LIGGGHTS' screen file (None without one)."""
    if not os.path.isfile(path):
        return None
    err = None
    with open(path, errors="replace") as fh:
        for line in fh:
            if line.startswith("ERROR"):
                err = line.strip()
    return err


def version_string() -> str:
    """LIGGGHTS's version line (``LIGGGHTS-PUBLIC 3.8.0``), read from the library's banner text."""
    path = None
    try:
        import ctypes.util
        for cand in ("/usr/lib/x86_64-linux-gnu/libliggghts.so.3", ctypes.util.find_library("liggghts") or ""):
            if cand and os.path.isfile(cand):
                path = cand
                break
        if path:
            with open(path, "rb") as fh:
                data = fh.read()
            i = data.find(b"LIGGGHTS-PUBLIC ")
            if i >= 0:
                end = data.find(b"\0", i)
                return data[i:end].decode("ascii", "replace").strip()
    except OSError:
        pass
    return "LIGGGHTS (unknown version)"

"""Fatrop driven through its OCP C interface, without CasADi's ``nlpsol``.

CasADi's Fatrop interface (``nlpsol(..., "fatrop", ...)``) assembles the block structure of the
problem's Jacobian and Hessian with one sparse assignment per stage, in a time quadratic in the
stages: 9-11 s for the 300 stages of a 60-s maneuver on the 0.1-s grid, against 0.07 s for
IPOPT's interface on the same NLP. :class:`FatropOCP` hands Fatrop the same problem in linear
time: a small C file (``fatrop_ocp.c``, compiled once per machine and CasADi version against the
``libfatrop`` and ``libblasfeo`` in the CasADi wheel) gives Fatrop its dimensions and the per-node
blocks, and the blocks are filled here, with index maps worked out once, from the NLP's own
whole-horizon functions (f, g, the gradient, the Jacobian, the Lagrangian's Hessian) evaluated
in place through CasADi's function buffers.

The problem is the one CasADi's interface poses, with the same conventions (Fatrop's node k
holds (u_k, x_k); the gap rows ``x_{k+1} - F(x_k, u_k)`` are its dynamics, their multipliers
enter the Lagrangian as ``lambda^T F``; a row or variable with equal bounds is an equality, one
with a finite bound an inequality, one with none is left out), so the iterates are the same.

References
----------
L. Vanroye, A. Sathya, J. De Schutter, W. Decré, "FATROP: A Fast Constrained Optimal Control
Problem Solver for Robot Trajectory Optimization and Control", IROS 2023.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from cueing.errors import SolverError
from cueing.washout.compiler import shared_library

_SOURCE = Path(__file__).with_name("fatrop_ocp.c")
_P = ctypes.POINTER(ctypes.c_double)
_JAC = ctypes.CFUNCTYPE(ctypes.c_int, _P)
_CV = ctypes.CFUNCTYPE(ctypes.c_int, _P, _P)
_SCALED = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_double, _P, _P)
#: Fatrop's statistics, in the order ``cueing_fatrop_stats`` writes them.
_STATS = ("compute_sd_time", "duinf_time", "eval_hess_time", "eval_jac_time", "eval_cv_time", "eval_grad_time",
          "eval_obj_time", "initialization_time", "time_total", "eval_hess_count", "eval_jac_count",
          "eval_cv_count", "eval_grad_count", "eval_obj_count", "iterations_count", "return_flag")


class _Ocp(ctypes.Structure):
    """``struct cueing_ocp`` of fatrop_ocp.c (the trailing FatropOcpCInterface is space only)."""

    _fields_ = [("K", ctypes.c_int)] + [(name, ctypes.POINTER(ctypes.c_int)) for name in ("nx", "nu", "ng", "ng_ineq")] \
        + [(name, _P) for name in ("BAbt", "RSQrqt", "Ggt", "Ggt_ineq")] \
        + [(name, ctypes.POINTER(ctypes.c_long)) for name in ("BAbt_offs", "RSQrqt_offs", "Ggt_offs", "Ggt_ineq_offs")] \
        + [("lower", _P), ("upper", _P), ("bounds_offs", ctypes.POINTER(ctypes.c_long)),
           ("x_init", _P), ("u_init", _P), ("x_offs", ctypes.POINTER(ctypes.c_long)),
           ("u_offs", ctypes.POINTER(ctypes.c_long)),
           ("jac", _JAC), ("cv", _CV), ("grad", _SCALED), ("obj", _SCALED), ("hess", _SCALED),
           ("interface", ctypes.c_void_p * 64)]


def _library(compiler: str | None, directory: Path):
    """The compiled fatrop_ocp.c (compiled by ``compiler`` into ``directory`` the first time), or
    None if there is no compiler, no Fatrop header in the CasADi wheel, the compile fails or the
    directory cannot be written."""
    import casadi

    casadi_dir = Path(casadi.__file__).parent
    fatrop = sorted(casadi_dir.glob("libfatrop.so*"))
    blasfeo = sorted(casadi_dir.glob("libblasfeo.so*"))
    header = casadi_dir / "include" / "fatrop" / "ocp" / "OCPCInterface.h"
    if not (fatrop and blasfeo and header.is_file() and compiler):
        return None
    path = shared_library(_SOURCE, flags=("-O2", f"-I{casadi_dir / 'include'}"),
                          libraries=(f"-L{casadi_dir}", f"-l:{fatrop[0].name}", f"-l:{blasfeo[0].name}",
                                     f"-Wl,-rpath,{casadi_dir}"),
                          key=casadi.__version__.encode() + header.read_bytes(), compiler=compiler, directory=directory)
    if path is None:
        return None
    try:
        library = ctypes.CDLL(str(path))
    except OSError:  # a library that cannot be loaded
        return None
    library.cueing_fatrop_ocp_size.restype = ctypes.c_size_t
    if library.cueing_fatrop_ocp_size() > ctypes.sizeof(_Ocp):  # a larger FatropOcpCInterface
        return None
    library.cueing_fatrop_create.restype = ctypes.c_void_p
    library.cueing_fatrop_create.argtypes = [ctypes.POINTER(_Ocp)]
    for name in ("cueing_fatrop_primal", "cueing_fatrop_dual"):
        getattr(library, name).restype = _P
        getattr(library, name).argtypes = [ctypes.c_void_p]
    library.cueing_fatrop_offsets.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_int)]
    library.cueing_fatrop_stats.argtypes = [ctypes.c_void_p, _P]
    fatrop_library = ctypes.CDLL(str(fatrop[0]))
    fatrop_library.fatrop_ocp_c_solve.argtypes = [ctypes.c_void_p]
    fatrop_library.fatrop_ocp_c_destroy.argtypes = [ctypes.c_void_p]
    fatrop_library.fatrop_ocp_c_option_type.argtypes = [ctypes.c_char_p]
    for kind, ctype in (("double", ctypes.c_double), ("int", ctypes.c_int), ("bool", ctypes.c_int)):
        getattr(fatrop_library, f"fatrop_ocp_c_set_option_{kind}").argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctype]
    return library, fatrop_library


class _Buffered:
    """A CasADi Function evaluated in place: its inputs and outputs are numpy arrays (the
    outputs hold their nonzeros)."""

    def __init__(self, function, inputs):
        self.buffer, self.call = function.buffer()
        self.outputs = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        self.sparsity = [function.sparsity_out(i) for i in range(function.n_out())]
        self._keep = list(inputs)
        for i, array in enumerate(inputs):
            self.buffer.set_arg(i, memoryview(array))
        for i, array in enumerate(self.outputs):
            self.buffer.set_res(i, memoryview(array))

    def __call__(self):
        self.call()
        return self.outputs


def _guard(method):
    """A callback that Fatrop calls from C: an exception is kept (and raised by the solve once
    Fatrop returns) instead of being lost in ctypes; after one, the callbacks do nothing."""
    def wrapped(self, *args):
        if self._error is None:
            try:
                method(self, *args)
            except BaseException as error:  # noqa: BLE001 - raised after the solve
                self._error = error
        return 0
    return wrapped


def _dense_rows(sparsity) -> np.ndarray:
    """Row index of each nonzero of a column vector's sparsity."""
    return np.asarray(sparsity.get_triplet()[0], dtype=np.int64)


class FatropOCP:
    """Fatrop on an NLP of stage structure, through its OCP C interface.

    Parameters
    ----------
    functions : dict
        CasADi Functions of the whole NLP, each ``(x, p[, lam_f, lam_g]) ->``: ``"nlp_f"`` (f),
        ``"nlp_g"`` (g), ``"nlp_grad_f"`` (grad f), ``"nlp_jac_g"`` (g, dg/dx) and ``"nlp_hess_l"``
        (the Lagrangian ``lam_f f + lam_g^T g``'s gradient and its full symmetric Hessian).
    x_columns, u_columns : list of (start, stop)
        The NLP columns of each node's states and inputs (contiguous; the last node has no inputs).
    gap_rows : list of (start, stop)
        The NLP rows ``x_{k+1} - F(x_k, u_k)`` of each node but the last, in the order of
        ``x_{k+1}``'s columns; their bounds must be zero.
    other_rows : list of (start, stop)
        Each node's other rows (constraints on its own x_k and u_k).
    options : dict
        Fatrop's options (``fatrop_ocp_c_set_option_*``).
    compiler : str or None
        The C compiler for the interface (None: there is none).
    directory : Path
        Where the compiled interface is kept.

    Raises
    ------
    SolverError
        The interface cannot be compiled or loaded here (no compiler or no Fatrop header): the
        caller falls back to CasADi's ``nlpsol``.
    """

    def __init__(self, functions: dict, x_columns, u_columns, gap_rows, other_rows, options: dict,
                 compiler: str | None, directory: Path):
        libraries = _library(compiler, Path(directory))
        if libraries is None:
            raise SolverError(f"FatropOCP: the Fatrop OCP interface cannot be compiled or loaded here (no C "
                              f"compiler, no Fatrop header in the CasADi wheel, or {directory} cannot be written)")
        self._lib, self._fatrop = libraries
        self.options = dict(options)
        self.K = len(x_columns)
        f = functions
        self.n_x, self.n_g = f["nlp_g"].size1_in(0), f["nlp_g"].size1_out(0)
        self._x, self._p = np.zeros(self.n_x), np.zeros(f["nlp_g"].size1_in(1))
        self._lam_f, self._lam_g = np.zeros(1), np.zeros(self.n_g)
        self._f = _Buffered(f["nlp_f"], [self._x, self._p])
        self._g = _Buffered(f["nlp_g"], [self._x, self._p])
        self._grad = _Buffered(f["nlp_grad_f"], [self._x, self._p])
        self._jac = _Buffered(f["nlp_jac_g"], [self._x, self._p])
        self._hess = _Buffered(f["nlp_hess_l"], [self._x, self._p, self._lam_f, self._lam_g])
        # Node and position in the node's (u_k, x_k) of every column; the node of every row.
        self.nx = np.array([b - a for a, b in x_columns], dtype=np.int32)
        self.nu = np.array([b - a for a, b in u_columns], dtype=np.int32)
        self._x_columns, self._u_columns = x_columns, u_columns
        node_of = np.full(self.n_x, -1, dtype=np.int64)
        position = np.full(self.n_x, -1, dtype=np.int64)
        for k, ((xa, xb), (ua, ub)) in enumerate(zip(x_columns, u_columns)):
            node_of[ua:ub], position[ua:ub] = k, np.arange(ub - ua)
            node_of[xa:xb], position[xa:xb] = k, self.nu[k] + np.arange(xb - xa)
        if (node_of < 0).any():
            raise ValueError("FatropOCP: every column must belong to a node")
        self._node_of, self._position = node_of, position
        self._gap_rows, self._other_rows = gap_rows, other_rows
        self._callbacks = (_JAC(self._eval_jac), _CV(self._eval_cv), _SCALED(self._eval_grad),
                           _SCALED(self._eval_obj), _SCALED(self._eval_hess))
        self._error = None

    # ----------------------------------------------------------------- the structure of one solve
    def _structure(self, lbx, ubx, lbg, ubg):
        """Index maps for these bounds: which rows and columns are equalities or inequalities,
        where every block lives, and where every nonzero of the Jacobian and Hessian goes."""
        K, nu, nx = self.K, self.nu, self.nx
        n = nu + nx
        eq_rows, ineq_rows, eq_cols, ineq_cols = [], [], [], []
        for k in range(K):
            a, b = self._other_rows[k]
            rows = np.arange(a, b)
            equal = lbg[rows] == ubg[rows]
            finite = np.isfinite(lbg[rows]) | np.isfinite(ubg[rows])
            eq_rows.append(rows[equal])
            ineq_rows.append(rows[~equal & finite])
            cols = np.concatenate([np.arange(*self._u_columns[k]), np.arange(*self._x_columns[k])])
            equal = lbx[cols] == ubx[cols]
            finite = np.isfinite(lbx[cols]) | np.isfinite(ubx[cols])
            eq_cols.append(cols[equal])
            ineq_cols.append(cols[~equal & finite])
        for k in range(K - 1):
            a, b = self._gap_rows[k]
            if b - a != nx[k + 1] or np.any(lbg[a:b] != 0) or np.any(ubg[a:b] != 0):
                raise ValueError(f"FatropOCP: node {k}'s gap rows must be {nx[k + 1]} rows with zero bounds")
        ng = np.array([r.size + c.size for r, c in zip(eq_rows, eq_cols)], dtype=np.int32)
        ng_ineq = np.array([r.size + c.size for r, c in zip(ineq_rows, ineq_cols)], dtype=np.int32)
        # One array for every block: BAbt, RSQrqt, Ggt, Ggt_ineq of node 0, then node 1, ...
        sizes = np.stack([(n + 1) * np.append(nx[1:], 0), (n + 1) * n, (n + 1) * ng, (n + 1) * ng_ineq], axis=1)
        starts = np.concatenate([[0], np.cumsum(sizes.ravel())[:-1]]).reshape(K, 4)
        blocks = np.zeros(int(sizes.sum()))
        # Where each row's value goes: kind 0 dynamics (column i of BAbt, sign -1), 1 equality
        # (Ggt column), 2 inequality (Ggt_ineq column), -1 none.
        row_kind = np.full(self.n_g, -1, dtype=np.int64)
        row_node = np.full(self.n_g, -1, dtype=np.int64)
        row_col = np.full(self.n_g, -1, dtype=np.int64)
        for k in range(K):
            if k < K - 1:
                a, b = self._gap_rows[k]
                row_kind[a:b], row_node[a:b], row_col[a:b] = 0, k, np.arange(b - a)
            row_kind[eq_rows[k]], row_node[eq_rows[k]], row_col[eq_rows[k]] = 1, k, np.arange(eq_rows[k].size)
            row_kind[ineq_rows[k]], row_node[ineq_rows[k]], row_col[ineq_rows[k]] = 2, k, np.arange(ineq_rows[k].size)
        ld = n + 1   # leading dimension of every block of a node

        def address(kind, node, col, pos):
            """Flat index into ``blocks`` of entry (pos, col) of block ``kind`` of ``node``."""
            return starts[node, kind] + col * ld[node] + pos

        # The Jacobian's nonzeros: the dynamics' (minus) into BAbt, the rows' into Ggt / Ggt_ineq;
        # the identity of x_{k+1} in the gap rows is Fatrop's own.
        r, c = (np.asarray(a, dtype=np.int64) for a in self._jac.sparsity[1].get_triplet())
        kind = row_kind[r]
        block_kind = np.where(kind == 0, 0, kind + 1)   # BAbt 0, Ggt 2, Ggt_ineq 3
        own = (kind >= 0) & (self._node_of[c] == row_node[r])
        nxt = (kind == 0) & (self._node_of[c] == row_node[r] + 1)
        if not np.all(own | nxt | (kind < 0)):
            raise ValueError("FatropOCP: a row depends on a column outside its node (and x_{k+1})")
        self._jac_src = np.flatnonzero(own)
        self._jac_dst = address(block_kind[own], row_node[r[own]], row_col[r[own]], self._position[c[own]])
        self._jac_sign = np.where(kind[own] == 0, -1.0, 1.0)
        # The rows' values (the last row of each block, and the constraint violations): dynamics
        # lbg - g = -g, equalities g - lbg, inequalities g; the same sign for their multipliers.
        rows = np.flatnonzero(row_kind >= 0)
        self._g_rows = rows
        self._g_dst = address(np.where(row_kind[rows] == 0, 0, row_kind[rows] + 1), row_node[rows], row_col[rows],
                              n[row_node[rows]])
        self._g_sign = np.where(row_kind[rows] == 0, -1.0, 1.0)
        self._g_shift = np.where(row_kind[rows] == 1, lbg[rows], 0.0)
        # The bound columns: identity entries (fixed), values x - lbx (equalities) or x.
        var_cols, var_dst, var_shift, var_lam = [], [], [], []
        for k in range(K):
            for kind_, cols, base in ((2, eq_cols[k], eq_rows[k].size), (3, ineq_cols[k], ineq_rows[k].size)):
                if cols.size == 0:
                    continue
                col = base + np.arange(cols.size)
                blocks[address(kind_, k, col, self._position[cols])] = 1.0
                var_cols.append(cols)
                var_dst.append(address(kind_, k, col, n[k]))
                var_shift.append(lbx[cols] if kind_ == 2 else np.zeros(cols.size))
                var_lam.append((kind_, k, col))
        cat = lambda parts: np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)
        self._var_cols, self._var_dst, self._var_shift = cat(var_cols), cat(var_dst), cat(var_shift)
        self._var_lam = var_lam
        # The Hessian's nonzeros into RSQrqt (block diagonal over the nodes), the gradient into
        # its last row.
        r, c = (np.asarray(a, dtype=np.int64) for a in self._hess.sparsity[1].get_triplet())
        if np.any(self._node_of[r] != self._node_of[c]):
            raise ValueError("FatropOCP: the Lagrangian's Hessian couples two nodes")
        node = self._node_of[c]
        self._hess_dst = address(1, node, self._position[c], self._position[r])
        self._lgrad_rows = _dense_rows(self._hess.sparsity[0])
        self._lgrad_dst = address(1, self._node_of, self._position, n[self._node_of])
        self._fgrad_rows = _dense_rows(self._grad.sparsity[0])
        bounds_lo = [np.concatenate([lbg[ineq_rows[k]], lbx[ineq_cols[k]]]) for k in range(K)]
        bounds_hi = [np.concatenate([ubg[ineq_rows[k]], ubx[ineq_cols[k]]]) for k in range(K)]
        self._lower, self._upper = np.concatenate(bounds_lo), np.concatenate(bounds_hi)
        self._bounds_offs = np.concatenate([[0], np.cumsum(ng_ineq)[:-1]]).astype(np.int64)
        self._ng, self._ng_ineq, self._starts, self._blocks = ng, ng_ineq, starts, blocks
        self._row_kind, self._row_node, self._row_col = row_kind, row_node, row_col

    def _offsets(self, solver):
        """Fatrop's offsets of each node in its primal and dual vectors, and the maps from them."""
        K = self.K
        out = (ctypes.c_int * (4 * K))()
        self._lib.cueing_fatrop_offsets(solver, out)
        offs = np.frombuffer(out, dtype=np.int32).reshape(4, K).astype(np.int64)
        ux, g_offs, g_ineq_offs, dyn = offs
        self.n_primal = int(ux[-1] + self.nu[-1] + self.nx[-1])
        self._primal_of = ux[self._node_of] + self._position       # primal index of each NLP column
        # Dual index of each row's multiplier (the rows of ``_g_rows``); the bound columns'.
        rows = self._g_rows
        kind, node, col = self._row_kind[rows], self._row_node[rows], self._row_col[rows]
        offsets = np.stack([dyn, g_offs, g_ineq_offs])   # by row kind
        self._dual_of_row = offsets[kind, node] + col
        self._var_dual = np.concatenate([(g_offs if kind_ == 2 else g_ineq_offs)[k] + col_
                                         for kind_, k, col_ in self._var_lam]) if self._var_lam else np.zeros(0, np.int64)
        # x_{k+1}'s columns, whose gradient Fatrop takes without the -lambda_k^T x_{k+1} term.
        self._next_cols = np.concatenate([np.arange(*self._x_columns[k + 1]) for k in range(K - 1)])
        self._next_dual = np.concatenate([dyn[k] + np.arange(self.nx[k + 1]) for k in range(K - 1)])
        self.n_dual = int(max(g_ineq_offs[-1] + self._ng_ineq[-1], g_offs[-1] + self._ng[-1],
                              dyn[-2] + self.nx[-1] if K > 1 else 0))

    # ----------------------------------------------------------------- the callbacks
    def _set_x(self, primal):
        np.take(np.ctypeslib.as_array(primal, shape=(self.n_primal,)), self._primal_of, out=self._x)

    @_guard
    def _eval_jac(self, primal):
        self._set_x(primal)
        g, jac = self._jac()
        blocks = self._blocks
        blocks[self._jac_dst] = jac[self._jac_src] * self._jac_sign
        blocks[self._g_dst] = g[self._g_rows] * self._g_sign - self._g_shift
        if self._var_cols.size:
            blocks[self._var_dst] = self._x[self._var_cols] - self._var_shift

    @_guard
    def _eval_cv(self, primal, res):
        self._set_x(primal)
        [g] = self._g()
        out = np.ctypeslib.as_array(res, shape=(self.n_dual,))
        out[self._dual_of_row] = g[self._g_rows] * self._g_sign - self._g_shift
        if self._var_cols.size:
            out[self._var_dual] = self._x[self._var_cols] - self._var_shift

    @_guard
    def _eval_grad(self, scale, primal, res):
        self._set_x(primal)
        [grad] = self._grad()
        out = np.ctypeslib.as_array(res, shape=(self.n_primal,))
        out[:] = 0.0
        out[self._primal_of[self._fgrad_rows]] = scale * grad

    @_guard
    def _eval_obj(self, scale, primal, res):
        self._set_x(primal)
        [f] = self._f()
        res[0] = scale * float(f[0])

    @_guard
    def _eval_hess(self, scale, primal, lam):
        self._set_x(primal)
        dual = np.ctypeslib.as_array(lam, shape=(self.n_dual,))
        self._lam_f[0] = scale
        self._lam_g[:] = 0.0
        self._lam_g[self._g_rows] = dual[self._dual_of_row] * self._g_sign
        grad, hess = self._hess()
        blocks = self._blocks
        blocks[self._hess_dst] = hess
        gradient = np.zeros(self.n_x)
        gradient[self._lgrad_rows] = grad
        gradient[self._next_cols] += dual[self._next_dual]
        if self._var_cols.size:
            gradient[self._var_cols] += dual[self._var_dual]
        blocks[self._lgrad_dst] = gradient

    # ----------------------------------------------------------------- solving
    def __call__(self, x0, p, lbx, ubx, lbg, ubg):
        """Solve from ``x0`` with parameters ``p`` and these bounds; returns ``{"x", "f"}`` (numpy)
        like a CasADi nlpsol, and keeps the statistics for :meth:`stats`."""
        lbx, ubx, lbg, ubg = (np.asarray(a, dtype=float).ravel() for a in (lbx, ubx, lbg, ubg))
        self._p[:] = np.asarray(p, dtype=float).ravel()
        self._structure(lbx, ubx, lbg, ubg)
        x_init = np.ascontiguousarray(np.asarray(x0, dtype=float).ravel())
        K = self.K
        i32 = lambda a: np.ascontiguousarray(a, dtype=np.int32)
        i64 = lambda a: np.ascontiguousarray(a, dtype=np.int64)
        keep = dict(nx=i32(self.nx), nu=i32(self.nu), ng=i32(self._ng), ng_ineq=i32(self._ng_ineq),
                    offs=[i64(self._starts[:, j]) for j in range(4)], bounds_offs=i64(self._bounds_offs),
                    x_offs=i64([a for a, _ in self._x_columns]), u_offs=i64([a for a, _ in self._u_columns]),
                    lower=np.ascontiguousarray(self._lower), upper=np.ascontiguousarray(self._upper), x0=x_init)
        ptr = lambda a, t: a.ctypes.data_as(ctypes.POINTER(t))
        blocks = ptr(self._blocks, ctypes.c_double)   # every kind of block in one array, at its offsets
        ocp = _Ocp(K, ptr(keep["nx"], ctypes.c_int), ptr(keep["nu"], ctypes.c_int), ptr(keep["ng"], ctypes.c_int),
                   ptr(keep["ng_ineq"], ctypes.c_int), *[blocks] * 4,
                   *[ptr(o, ctypes.c_long) for o in keep["offs"]], ptr(keep["lower"], ctypes.c_double),
                   ptr(keep["upper"], ctypes.c_double), ptr(keep["bounds_offs"], ctypes.c_long),
                   ptr(x_init, ctypes.c_double), ptr(x_init, ctypes.c_double), ptr(keep["x_offs"], ctypes.c_long),
                   ptr(keep["u_offs"], ctypes.c_long), *self._callbacks)
        solver = self._lib.cueing_fatrop_create(ctypes.byref(ocp))
        if not solver:
            raise SolverError("FatropOCP: Fatrop could not be created for this problem")
        try:
            self._offsets(solver)
            for name, value in self.options.items():
                self._set_option(solver, name, value)
            self._error = None
            ret = self._fatrop.fatrop_ocp_c_solve(solver)
            if self._error is not None:
                raise self._error
            primal = np.ctypeslib.as_array(self._lib.cueing_fatrop_primal(solver), shape=(self.n_primal,))
            x = primal[self._primal_of].copy()
            stats = np.zeros(16)
            self._lib.cueing_fatrop_stats(solver, stats.ctypes.data_as(_P))
        finally:
            self._fatrop.fatrop_ocp_c_destroy(solver)
        self._x[:] = x
        [f] = self._f()
        fatrop = dict(zip(_STATS, stats.tolist()))
        self._stats = {"fatrop": fatrop, "iter_count": int(fatrop["iterations_count"]), "return_status": int(ret),
                       "success": ret == 0}
        return {"x": x, "f": float(f[0])}

    def stats(self) -> dict:
        """The last solve's statistics: ``iter_count``, ``return_status`` (Fatrop's return code),
        ``success`` and Fatrop's own (``fatrop``: times [s] and counts)."""
        return self._stats

    def _set_option(self, solver, name: str, value) -> None:
        kind = self._fatrop.fatrop_ocp_c_option_type(name.encode())
        setters = {0: ("double", float), 1: ("int", int), 2: ("bool", bool)}
        if kind not in setters:
            raise SolverError(f"FatropOCP: Fatrop has no option {name!r} of a numeric or boolean type")
        setter, cast = setters[kind]
        getattr(self._fatrop, f"fatrop_ocp_c_set_option_{setter}")(solver, name.encode(), cast(value))

"""Numeric zero-dynamics analysis of a :class:`~spline_plant.engine.ControlAffinePlant`.

For chosen outputs ``y_i = h_i(x)`` the tool computes, at a point ``x0`` (and frozen time ``t``):

1. the relative degrees ``r_i``: the smallest ``r`` with ``L_g L_f^(r-1) h_i(x0) != 0``;
2. the decoupling matrix ``A_ij = L_gj L_f^(r_i-1) h_i`` and ``b_i = L_f^(r_i) h_i``;
3. the zero-output manifold ``Z* = {x : L_f^k h_i(x) = 0, k < r_i}``, parametrised by
   complementary state coordinates ``eta = S x`` (a selection of states);
4. ``u*(x)`` solving ``A(x) u = -b(x)`` on ``Z*`` (minimum-norm when inputs are redundant), the
   zero dynamics ``eta_dot = S (f + g u*)``, their Jacobian at ``eta0`` and its eigenvalues;
5. whether ``eta0`` is an equilibrium, a *relative* equilibrium (some coordinates are cyclic:
   the field does not depend on them, yet they drift at a constant rate, like ``v_x`` under a
   constant thrust), or neither; and the local verdict (minimum phase / critical / nonminimum
   phase) from the eigenvalues of the non-cyclic block.

Lie derivatives are numeric: fourth-order central differences, nested once per order. An output
that is a state (its name is a state name) is handled exactly at levels 0 and 1, so for the usual
mechanical outputs of relative degree <= 2 only one level of differencing is ever nested; the
truncation and rounding errors are then ~1e-12 relative. ``invariant_zeros`` gives an
independent route on the linearisation (Rosenbrock pencil).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..engine import ControlAffinePlant
from ..errors import PlantError

FloatArray = NDArray[np.float64]

__all__ = [
    "ZeroDynamicsError",
    "OutputMap",
    "resolve_outputs",
    "LieCalculator",
    "relative_degree",
    "decoupling_matrix",
    "decoupling_analysis",
    "ZeroDynamics",
    "ZeroDynamicsResult",
    "linearize",
    "invariant_zeros",
]


class ZeroDynamicsError(PlantError, ValueError):
    """The zero dynamics are not defined as asked (no relative degree, singular decoupling matrix...)."""


# ----------------------------------------------------------------------------- outputs
@dataclasses.dataclass(frozen=True)
class OutputMap:
    """Outputs to analyse.

    Attributes
    ----------
    names : tuple of str
        Output names.
    fun : callable
        ``h(x) -> ndarray, shape (p,)``.
    rows : tuple of (int or None)
        For each output, the state index when the output is that state (exact derivatives), else None.
    """

    names: tuple[str, ...]
    fun: Callable[[FloatArray], FloatArray]
    rows: tuple[int | None, ...]

    def __len__(self) -> int:
        return len(self.names)


def resolve_outputs(plant: ControlAffinePlant, outputs: Sequence[str] | None = None) -> OutputMap:
    """Map output names to functions: a state name selects that state; otherwise a plant output.

    Parameters
    ----------
    outputs : sequence of str, optional
        Names of states or of ``plant.outputs``; default ``plant.outputs.names``.
    """
    names = tuple(plant.outputs.names if outputs is None else outputs)
    if not names:
        raise ValueError("outputs: need at least one output")
    rows: list[int | None] = []
    out_idx: list[int | None] = []
    for n in names:
        if n in plant.states.names:
            rows.append(plant.states.index(n))
            out_idx.append(None)
        elif n in plant.outputs.names:
            rows.append(None)
            out_idx.append(plant.outputs.index(n))
        else:
            raise ValueError(f"outputs: {n!r} is neither a state {plant.states.names} nor an output {plant.outputs.names}")

    def fun(x: FloatArray) -> FloatArray:
        y = None
        vals = []
        for r, o in zip(rows, out_idx):
            if r is not None:
                vals.append(x[r])
            else:
                if y is None:
                    y = np.asarray(plant.output(x), dtype=float)
                vals.append(y[o])
        return np.array(vals, dtype=float)

    return OutputMap(names=names, fun=fun, rows=tuple(rows))


# ----------------------------------------------------------------------------- Lie derivatives
def _fd_jacobian(fun: Callable[[FloatArray], FloatArray], x: FloatArray, rel_step: float) -> FloatArray:
    """Fourth-order central-difference Jacobian, shape (m, n) (m = 1 for a scalar function)."""
    x = np.asarray(x, dtype=float)
    cols = []
    for j in range(x.size):
        h = rel_step * max(1.0, abs(x[j]))
        e = np.zeros_like(x)
        e[j] = h
        fp1, fm1 = np.atleast_1d(fun(x + e)), np.atleast_1d(fun(x - e))
        fp2, fm2 = np.atleast_1d(fun(x + 2 * e)), np.atleast_1d(fun(x - 2 * e))
        cols.append((8.0 * (fp1 - fm1) - (fp2 - fm2)) / (12.0 * h))
    return np.column_stack(cols)


class LieCalculator:
    """Numeric ``L_f^k h_i`` and ``L_g L_f^k h_i`` at frozen time ``t``.

    Parameters
    ----------
    plant : ControlAffinePlant
    omap : OutputMap
    t : float
        Time at which ``f(t, x)``, ``g(t, x)`` are frozen [s].
    rel_step : float
        Relative finite-difference step (per state, scaled by ``max(1, |x_j|)``).
    """

    def __init__(self, plant: ControlAffinePlant, omap: OutputMap, t: float = 0.0, rel_step: float = 1e-3) -> None:
        self.plant = plant
        self.omap = omap
        self.t = float(t)
        self.rel_step = float(rel_step)
        self._df_key: bytes | None = None
        self._df: FloatArray | None = None

    def f(self, x: FloatArray) -> FloatArray:
        return np.asarray(self.plant.f(self.t, x), dtype=float)

    def g(self, x: FloatArray) -> FloatArray:
        return np.asarray(self.plant.g(self.t, x), dtype=float)

    def df(self, x: FloatArray) -> FloatArray:
        """Jacobian of the drift ``f`` at ``x`` (cached for the last ``x``), shape (n, n)."""
        key = np.asarray(x, dtype=float).tobytes()
        if key != self._df_key:
            self._df = _fd_jacobian(self.f, x, self.rel_step)
            self._df_key = key
        assert self._df is not None
        return self._df

    def phi(self, i: int, k: int, x: FloatArray) -> float:
        """``L_f^k h_i(x)``."""
        row = self.omap.rows[i]
        if k == 0:
            return float(x[row]) if row is not None else float(self.omap.fun(x)[i])
        if k == 1 and row is not None:
            return float(self.f(x)[row])
        return float(self.grad(i, k - 1, x) @ self.f(x))

    def grad(self, i: int, k: int, x: FloatArray) -> FloatArray:
        """Gradient of ``L_f^k h_i`` at ``x``, shape (n,)."""
        row = self.omap.rows[i]
        if row is not None and k == 0:
            e = np.zeros(np.size(x))
            e[row] = 1.0
            return e
        if row is not None and k == 1:
            return self.df(x)[row].copy()
        return _fd_jacobian(lambda z: np.array([self.phi(i, k, z)]), x, self.rel_step)[0]

    def lg(self, i: int, k: int, x: FloatArray) -> tuple[FloatArray, float]:
        """``L_g L_f^k h_i(x)``, shape (m,), and the Cauchy-Schwarz scale ``|grad| |g|``."""
        gr = self.grad(i, k, x)
        G = self.g(x)
        return gr @ G, float(np.linalg.norm(gr) * np.linalg.norm(G))


def relative_degree(
    plant: ControlAffinePlant,
    x: ArrayLike,
    outputs: Sequence[str] | None = None,
    *,
    t: float = 0.0,
    rtol: float = 1e-7,
    rel_step: float = 1e-3,
) -> tuple[int, ...]:
    """Relative degree of each output at ``x`` (``ZeroDynamicsError`` if some output never sees ``u``).

    ``L_g L_f^k h_i`` counts as nonzero when it exceeds ``rtol`` times ``|grad L_f^k h_i| |g|``.
    """
    x = np.asarray(x, dtype=float)
    lie = LieCalculator(plant, resolve_outputs(plant, outputs), t, rel_step)
    return _relative_degree(lie, x, rtol)


def _relative_degree(lie: LieCalculator, x: FloatArray, rtol: float) -> tuple[int, ...]:
    n = x.size
    out = []
    for i, name in enumerate(lie.omap.names):
        for k in range(n):
            v, scale = lie.lg(i, k, x)
            if scale > 0.0 and np.max(np.abs(v)) > rtol * scale:
                out.append(k + 1)
                break
        else:
            raise ZeroDynamicsError(f"outputs: {name!r} has no relative degree <= n = {n} at x = {x.tolist()}")
    return tuple(out)


def decoupling_matrix(
    plant: ControlAffinePlant,
    x: ArrayLike,
    outputs: Sequence[str] | None = None,
    rel_deg: Sequence[int] | None = None,
    *,
    t: float = 0.0,
    rel_step: float = 1e-3,
) -> tuple[FloatArray, FloatArray]:
    """Decoupling matrix ``A`` (p, m) and ``b = (L_f^{r_i} h_i)`` (p,) at ``x``: ``y^(r) = b + A u``."""
    x = np.asarray(x, dtype=float)
    lie = LieCalculator(plant, resolve_outputs(plant, outputs), t, rel_step)
    r = tuple(rel_deg) if rel_deg is not None else _relative_degree(lie, x, 1e-7)
    return _decoupling(lie, x, r)


def _decoupling(lie: LieCalculator, x: FloatArray, r: Sequence[int]) -> tuple[FloatArray, FloatArray]:
    A = np.array([lie.lg(i, ri - 1, x)[0] for i, ri in enumerate(r)])
    b = np.array([lie.phi(i, ri, x) for i, ri in enumerate(r)])
    return A, b


def decoupling_analysis(A: ArrayLike, rtol: float = 1e-9) -> dict[str, Any]:
    """Rank, singular values and null spaces of a decoupling matrix ``A`` (p, m).

    Returns
    -------
    dict with ``rank``, ``singular_values``, ``input_null_space`` (m, m - rank) (input
    combinations with no effect on the outputs' derivatives) and ``output_null_space``
    (p, p - rank) (row combinations of ``A`` that vanish).
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    U, s, Vt = np.linalg.svd(A)
    tol = rtol * (s[0] if s.size else 0.0)
    rank = int(np.sum(s > tol))
    return {
        "rank": rank,
        "singular_values": s,
        "input_null_space": Vt[rank:].T,
        "output_null_space": U[:, rank:],
    }


# ----------------------------------------------------------------------------- zero dynamics
@dataclasses.dataclass
class ZeroDynamicsResult:
    """Local analysis of the zero dynamics at ``eta0``.

    Attributes
    ----------
    eta_names : tuple of str
        Coordinates of the zero dynamics (states).
    eta0 : ndarray, shape (d,)
    drift : ndarray, shape (d,)
        ``eta_dot`` at ``eta0``.
    jacobian : ndarray, shape (d, d)
    eigenvalues : ndarray of complex, shape (d,)
    kind : str
        ``"equilibrium"``, ``"relative equilibrium"`` or ``"not an equilibrium"``.
    cyclic : tuple of str
        Coordinates the field does not depend on (zero Jacobian column).
    block_eigenvalues : ndarray of complex
        Eigenvalues of the non-cyclic block (the cyclic coordinates add zeros).
    stability : str
        ``"asymptotically stable"``, ``"critical"`` (eigenvalues on the imaginary axis: the
        linearisation is inconclusive) or ``"unstable"``.
    verdict : str
        ``"minimum phase"``, ``"critical (linearisation inconclusive)"`` or ``"nonminimum phase"``,
        local, at this point.
    """

    outputs: tuple[str, ...]
    relative_degree: tuple[int, ...]
    decoupling: FloatArray
    decoupling_rank: int
    decoupling_singular_values: FloatArray
    u_star: FloatArray
    redundant_inputs: FloatArray
    redundant_inputs_effect: float
    eta_names: tuple[str, ...]
    eta0: FloatArray
    x0: FloatArray
    drift: FloatArray
    jacobian: FloatArray
    eigenvalues: NDArray[np.complex128]
    kind: str
    cyclic: tuple[str, ...]
    block_eigenvalues: NDArray[np.complex128]
    stability: str
    verdict: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable dict (complex numbers as ``[re, im]``)."""
        def c(z: Any) -> list[list[float]]:
            return [[float(np.real(v)), float(np.imag(v))] for v in np.atleast_1d(z)]
        return {
            "outputs": list(self.outputs),
            "relative_degree": [int(r) for r in self.relative_degree],
            "decoupling_matrix": _tolist(self.decoupling),
            "decoupling_rank": int(self.decoupling_rank),
            "decoupling_singular_values": _tolist(self.decoupling_singular_values),
            "u_star": _tolist(self.u_star),
            "redundant_input_directions": _tolist(self.redundant_inputs),
            "redundant_inputs_effect": float(self.redundant_inputs_effect),
            "eta": list(self.eta_names),
            "eta0": _tolist(self.eta0),
            "x0": _tolist(self.x0),
            "drift": _tolist(self.drift),
            "jacobian": _tolist(self.jacobian),
            "eigenvalues": c(self.eigenvalues),
            "kind": self.kind,
            "cyclic": list(self.cyclic),
            "block_eigenvalues": c(self.block_eigenvalues),
            "stability": self.stability,
            "verdict": self.verdict,
        }


def _tolist(a: Any) -> Any:
    return np.asarray(a, dtype=float).tolist()


class ZeroDynamics:
    """Zero dynamics of ``plant`` for ``outputs`` around ``point``.

    Parameters
    ----------
    plant : ControlAffinePlant
    point : array_like, shape (n,)
        A state on (or near) the zero-output manifold; it fixes the relative degree, the
        complementary coordinates and the Newton starting point.
    outputs : sequence of str, optional
        Output names (states or plant outputs); default the plant's outputs.
    t : float
        Frozen time [s] for time-varying plants.
    eta_states : sequence of str, optional
        Complementary coordinates; default: greedily the first states (in state order) that
        complete the constraint Jacobian to full rank.
    rel_step : float
        Relative finite-difference step.
    rank_rtol : float
        Relative tolerance of the decoupling-matrix rank.

    Raises
    ------
    ZeroDynamicsError
        If some output has no relative degree, or the decoupling matrix at ``point`` has rank
        smaller than the number of outputs (no vector relative degree).
    """

    def __init__(
        self,
        plant: ControlAffinePlant,
        point: ArrayLike,
        outputs: Sequence[str] | None = None,
        *,
        t: float = 0.0,
        eta_states: Sequence[str] | None = None,
        rel_step: float = 1e-3,
        rank_rtol: float = 1e-9,
    ) -> None:
        self.plant = plant
        self.x_ref = np.asarray(point, dtype=float).copy()
        if self.x_ref.shape != (plant.n_states,):
            raise ValueError(f"point: expected shape ({plant.n_states},), got {self.x_ref.shape}")
        self.omap = resolve_outputs(plant, outputs)
        self.lie = LieCalculator(plant, self.omap, t, rel_step)
        self.t = float(t)
        self.rank_rtol = rank_rtol
        self.rel_deg = _relative_degree(self.lie, self.x_ref, 1e-7)
        A, _ = _decoupling(self.lie, self.x_ref, self.rel_deg)
        info = decoupling_analysis(A, rank_rtol)
        self.decoupling_info = info
        if info["rank"] < len(self.omap):
            raise ZeroDynamicsError(
                f"outputs {self.omap.names}: decoupling matrix has rank {info['rank']} < {len(self.omap)} at the point "
                f"(singular values {np.array2string(info['singular_values'], precision=3)}); no vector relative degree"
            )
        self._cons = [(i, k) for i, r in enumerate(self.rel_deg) for k in range(r)]
        n = plant.n_states
        rho = len(self._cons)
        if rho > n:
            raise ZeroDynamicsError(f"outputs: total relative degree {rho} exceeds n = {n}")
        dphi = self._constraint_jacobian(self.x_ref)
        if eta_states is None:
            sel: list[int] = []
            M = dphi
            for j in range(n):
                if len(sel) == n - rho:
                    break
                e = np.zeros((1, n))
                e[0, j] = 1.0
                trial = np.vstack([M, e])
                if np.linalg.matrix_rank(trial, tol=1e-9 * max(1.0, np.abs(trial).max())) == trial.shape[0]:
                    sel.append(j)
                    M = trial
        else:
            sel = [plant.states.index(s) for s in eta_states]
        self.eta_idx = np.array(sel, dtype=int)
        self.eta_names = tuple(plant.states.names[j] for j in sel)
        K = np.vstack([dphi, np.eye(n)[self.eta_idx]]) if rho else np.eye(n)[self.eta_idx]
        if K.shape != (n, n) or np.linalg.matrix_rank(K) < n:
            raise ZeroDynamicsError(f"eta_states: {self.eta_names} do not complete the constraints to coordinates")
        self._Kinv = np.linalg.inv(K)

    # ------------------------------------------------------------------ manifold
    @property
    def dimension(self) -> int:
        return int(self.eta_idx.size)

    def constraints(self, x: FloatArray) -> FloatArray:
        """``(L_f^k h_i(x))`` for ``k < r_i``, shape (sum r_i,)."""
        return np.array([self.lie.phi(i, k, x) for i, k in self._cons])

    def _constraint_jacobian(self, x: FloatArray) -> FloatArray:
        if not self._cons:
            return np.zeros((0, x.size))
        return np.array([self.lie.grad(i, k, x) for i, k in self._cons])

    def eta_of(self, x: ArrayLike) -> FloatArray:
        return np.asarray(x, dtype=float)[self.eta_idx]

    def manifold_state(self, eta: ArrayLike, x_guess: ArrayLike | None = None, tol: float = 1e-13) -> FloatArray:
        """The state on ``Z*`` with coordinates ``eta`` (chord Newton, Jacobian from the point)."""
        eta = np.asarray(eta, dtype=float)
        x = (self.x_ref if x_guess is None else np.asarray(x_guess, dtype=float)).copy()
        x[self.eta_idx] = eta
        Kinv = self._Kinv
        for it in range(50):
            res = np.concatenate([self.constraints(x), x[self.eta_idx] - eta])
            scale = 1.0 + np.linalg.norm(x)
            if np.linalg.norm(res) <= tol * scale:
                return x
            x = x - Kinv @ res
            if it == 10:     # slow: refresh the Jacobian (full Newton from here on)
                K = np.vstack([self._constraint_jacobian(x), np.eye(x.size)[self.eta_idx]])
                Kinv = np.linalg.inv(K)
        raise ZeroDynamicsError(f"manifold_state: Newton did not converge for eta = {eta.tolist()}")

    # ------------------------------------------------------------------ inputs and field
    def u_star(self, x: FloatArray) -> FloatArray:
        """Input keeping the outputs at zero: ``A(x) u = -b(x)`` (minimum-norm if redundant), shape (m,)."""
        A, b = _decoupling(self.lie, x, self.rel_deg)
        return np.linalg.lstsq(A, -b, rcond=None)[0]

    def vector_field(self, eta: ArrayLike) -> FloatArray:
        """``eta_dot = S (f + g u*)`` on ``Z*``, shape (d,)."""
        x = self.manifold_state(eta)
        u = self.u_star(x)
        return np.asarray(self.plant.rhs(self.t, x, u), dtype=float)[self.eta_idx]

    def jacobian(self, eta: ArrayLike | None = None, rel_step: float = 1e-4) -> FloatArray:
        """Jacobian of the zero dynamics at ``eta`` (default: the point), shape (d, d)."""
        eta0 = self.eta_of(self.x_ref) if eta is None else np.asarray(eta, dtype=float)
        if self.dimension == 0:
            return np.zeros((0, 0))
        return _fd_jacobian(self.vector_field, eta0, rel_step)

    def analyze(self, eta: ArrayLike | None = None, eq_tol: float = 1e-7) -> ZeroDynamicsResult:
        """Local analysis at ``eta`` (default: the point's coordinates)."""
        eta0 = self.eta_of(self.x_ref) if eta is None else np.asarray(eta, dtype=float)
        x0 = self.manifold_state(eta0)
        A, b = _decoupling(self.lie, x0, self.rel_deg)
        info = decoupling_analysis(A, self.rank_rtol)
        u0 = self.u_star(x0)
        Nin = info["input_null_space"]
        G = self.lie.g(x0)
        effect = float(np.linalg.norm(G @ Nin) / max(np.linalg.norm(G), 1e-300)) if Nin.size else 0.0
        F0 = self.vector_field(eta0)
        J = self.jacobian(eta0)
        d = J.shape[0]
        eig = np.linalg.eigvals(J) if d else np.zeros(0, complex)
        jscale = max(1.0, float(np.abs(J).max()) if d else 1.0)
        cyc = [j for j in range(d) if np.linalg.norm(J[:, j]) <= 1e-7 * jscale]
        ftol = eq_tol * max(1.0, jscale * (1.0 + float(np.linalg.norm(eta0))))
        nc = [j for j in range(d) if j not in cyc]
        if d == 0 or np.max(np.abs(F0)) <= ftol:
            kind = "equilibrium"
            cyc_drifting: list[int] = []
        elif all(abs(F0[j]) <= ftol for j in nc):
            kind = "relative equilibrium"
            cyc_drifting = [j for j in cyc if abs(F0[j]) > ftol]
        else:
            kind = "not an equilibrium"
            cyc_drifting = []
        # eigenvalues of the block that matters: drop cyclic coordinates at a relative equilibrium
        keep = nc if kind == "relative equilibrium" else list(range(d))
        block = np.linalg.eigvals(J[np.ix_(keep, keep)]) if keep else np.zeros(0, complex)
        etol = 1e-7 * max(1.0, float(np.max(np.abs(block))) if block.size else 1.0)
        if block.size == 0 or np.all(block.real < -etol):
            stability, verdict = "asymptotically stable", "minimum phase"
        elif np.any(block.real > etol):
            stability, verdict = "unstable", "nonminimum phase"
        else:
            stability, verdict = "critical", "critical (linearisation inconclusive)"
        if kind == "not an equilibrium":
            verdict = "undetermined (not an equilibrium of the zero dynamics)"
        return ZeroDynamicsResult(
            outputs=self.omap.names,
            relative_degree=self.rel_deg,
            decoupling=A,
            decoupling_rank=info["rank"],
            decoupling_singular_values=info["singular_values"],
            u_star=u0,
            redundant_inputs=Nin,
            redundant_inputs_effect=effect,
            eta_names=self.eta_names,
            eta0=eta0,
            x0=x0,
            drift=F0,
            jacobian=J,
            eigenvalues=eig,
            kind=kind,
            cyclic=tuple(self.eta_names[j] for j in (cyc_drifting if kind == "relative equilibrium" else cyc)),
            block_eigenvalues=block,
            stability=stability,
            verdict=verdict,
        )

    def simulate(self, eta0: ArrayLike, t_final: float, dt: float) -> tuple[FloatArray, FloatArray]:
        """RK4 orbit of the zero dynamics, returns ``(t, eta)`` with shapes (k,), (k, d)."""
        n = int(round(t_final / dt))
        eta = np.asarray(eta0, dtype=float).copy()
        out = [eta.copy()]
        F = self.vector_field
        for _ in range(n):
            k1 = F(eta)
            k2 = F(eta + 0.5 * dt * k1)
            k3 = F(eta + 0.5 * dt * k2)
            k4 = F(eta + dt * k3)
            eta = eta + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
            out.append(eta.copy())
        return np.arange(n + 1) * dt, np.array(out)


# ----------------------------------------------------------------------------- linearisation route
def linearize(
    plant: ControlAffinePlant,
    x: ArrayLike,
    u: ArrayLike,
    outputs: Sequence[str] | None = None,
    *,
    t: float = 0.0,
    rel_step: float = 1e-5,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``A = d rhs/dx``, ``B = g(t, x)``, ``C = dh/dx`` at ``(x, u)`` (finite differences)."""
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    omap = resolve_outputs(plant, outputs)
    A = _fd_jacobian(lambda z: np.asarray(plant.rhs(t, z, u), dtype=float), x, rel_step)
    B = np.asarray(plant.g(t, x), dtype=float)
    C = _fd_jacobian(omap.fun, x, rel_step)
    return A, B, C


def invariant_zeros(A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike | None = None) -> NDArray[np.complex128]:
    """Finite invariant zeros of a square ``(A, B, C, D)``: generalized eigenvalues of the Rosenbrock pencil."""
    import scipy.linalg  # noqa: PLC0415

    A = np.asarray(A, dtype=float)
    B = np.atleast_2d(np.asarray(B, dtype=float))
    C = np.atleast_2d(np.asarray(C, dtype=float))
    n, m = B.shape
    p = C.shape[0]
    if p != m:
        raise ValueError(f"C: need as many outputs as inputs for the pencil, got p={p}, m={m}")
    D = np.zeros((p, m)) if D is None else np.atleast_2d(np.asarray(D, dtype=float))
    M = np.block([[A, B], [C, D]])
    E = np.block([[np.eye(n), np.zeros((n, m))], [np.zeros((p, n)), np.zeros((p, m))]])
    w = scipy.linalg.eigvals(M, E)
    w = w[np.isfinite(w)]
    return w[np.abs(w) < 1e8 * max(1.0, np.abs(A).max())]

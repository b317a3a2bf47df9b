r"""Ground resonance: the linear time-invariant model of an isotropic rotor of N >= 3
lag-hinged blades on a support with in-plane dynamics, in multi-blade (Coleman)
coordinates; its eigenvalues against rotor speed, the unstable speed range and the range's
derivatives with respect to design parameters.

References: R. P. Coleman & A. M. Feingold, "Theory of self-excited mechanical
oscillations of helicopter rotors with hinged blades", NACA Report 1351 (1958);
M. L. Deutsch, "Ground vibrations of helicopters", J. Aeronaut. Sci. 13(5), 1946;
W. Johnson, *Helicopter Theory*, Princeton University Press 1980, ch. 12 (ground
resonance).  The equations below are derived here from the Lagrangian of the system.

**Model.**  The rotor turns at the constant speed ``Omega`` (rad/s) about the shaft
``a1 x a2``, where ``(a1, a2)`` are the two in-plane axes of the fixed frame; the hub's
in-plane displacement is ``u = (u1, u2) = Phi q`` (m), ``q`` the support's ``n``
generalised coordinates with ``M_s q'' + C_s q' + K_s q = -Phi^T f_rotor``.  Blade ``k``
(azimuth ``psi_k = Omega t + 2 pi k / N`` from ``a1`` towards ``a2``) is a rigid body on a
lag hinge at radius ``e`` (m), with mass ``m_b`` (kg), first moment ``S_b`` (kg m) and
inertia ``I_b`` (kg m^2) about the hinge, a lag spring ``k_lag`` (N m/rad) and damper
``c_lag`` (N m s/rad); the lag angle ``zeta_k`` is positive in the direction of rotation.
Linearised about ``zeta = 0, u = 0``:

    I_b zeta_k'' + c_lag zeta_k' + (k_lag + e S_b Omega^2) zeta_k
        + S_b (-u1'' sin psi_k + u2'' cos psi_k) = 0,
    f_rotor = N m_b u'' + S_b sum_k d^2/dt^2 [-zeta_k sin psi_k, zeta_k cos psi_k].

With the cyclic lag coordinates ``zeta_c = 2/N sum zeta_k cos psi_k``,
``zeta_s = 2/N sum zeta_k sin psi_k`` (the hub direction of the blades' centre-of-mass
shift), the identities ``sum_k e^{i psi_k} = sum_k e^{2 i psi_k} = 0`` (N >= 3) make the
system time invariant, in the fixed frame, with ``x = (q, zeta_c, zeta_s)``:

    M = [[M_s + N m_b Phi^T Phi, (N S_b/2) Phi^T J], [(N S_b/2) J^T Phi, (N I_b/2) 1]],
    C = [[C_s, 0], [0, (N/2) (c_lag 1 + 2 I_b Omega J^T)]],
    K = [[K_s, 0], [0, (N/2) ((k_lag + (e S_b - I_b) Omega^2) 1 + c_lag Omega J^T)]],

``J = [[0, -1], [1, 0]]``; ``M x'' + C x' + K x = 0``.  (The collective lag mode, and for
even N the differential one, do not move the hub and are left out.)  For an isotropic
support ``M_s = m 1``, ``K_s = k 1`` it reduces to Coleman's characteristic equation
``(m_t s^2 + c_h s + k)(I_b (s - i Omega)^2 + c_lag (s - i Omega) + K_zeta) = (N S_b^2/2) s^4``
with ``m_t = m + N m_b`` and ``K_zeta = k_lag + e S_b Omega^2``.

**Without damping** (``C_s = 0``, ``c_lag = 0``) the system is gyroscopic
(``M``, ``K`` symmetric, ``C`` skew): it is neutrally stable (all eigenvalues imaginary)
except where two frequencies coalesce and split into ``+-sigma + i omega`` (the regressing
lag mode ``Omega - nu`` with a support mode); the boundaries of the unstable range are the
coalescence points.  Near them the smooth indicator ``m = -((lam_a - lam_b)/2)^2`` of the
colliding pair, ``(Delta omega / 2)^2 > 0`` before and ``-sigma^2 < 0`` after, is solved
for ``m = 0`` by a bracketed search (Brent).  Its derivatives follow from the Hermitian
dynamic matrix ``H(omega) = K - omega^2 M + i omega C``: at the coalescence ``(omega*,
Omega*)`` its eigenvalue ``mu`` is 0 and stationary in ``omega``, so (implicit function
theorem, envelope) ``dOmega*/dp = -(v^H H_p v)/(v^H H_Omega v)``, ``v`` its null vector.
**With damping** the boundary is where ``sigma = max Re lambda`` crosses 0 and
``dOmega*/dp = -(dsigma/dp)/(dsigma/dOmega)``, ``dlambda = w^H dA v / (w^H v)`` (``v``,
``w``: right and left eigenvectors of the first-order matrix ``A``).  Both are
:func:`jax.custom_jvp` rules: :func:`unstable_range` is differentiable (forward and
reverse) outside ``jax.jit``.

**From a jfvbeam model** (:func:`from_windmill`, :func:`support_from_model`): the support is
the structure without the blades, linearised by :func:`~jfvbeam.analyses.modal.linearize`
about its reference configuration (non-rotating), the joint constraints eliminated on the
null space of their Jacobian (with the hub's spin about the shaft locked: it carries only
the collective lag mode) and condensed statically (Guyan) on the hub's two in-plane
translations (``reduction="guyan"``, symmetric 2x2 ``M_s``, ``K_s``), or kept whole
(``reduction="none"``: the finite-volume stiffness is not symmetric, so use it for
eigenvalues only).  The blades' ``m_b``, ``S_b``, ``I_b`` and ``e`` come from the rigid
bodies on the blade nodes.  Everything is a pure jnp function of
:class:`~jfvbeam.model.Params` (the constraint null space depends on the geometry only and
is held fixed: derivatives with respect to positions are not supported).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["Rotor", "Support", "GroundResonanceModel", "coleman_matrices", "state_matrix", "eigenvalues",
           "max_real_part", "unstable_frequency", "hub_frequencies", "unstable_range", "UnstableRange",
           "SupportReduction", "prepare_support", "support_from_model", "rotor_from_bodies", "windmill_support",
           "from_windmill", "scale_beam_stiffness"]

_J = np.array([[0.0, -1.0], [1.0, 0.0]])


class Rotor(NamedTuple):
    """Isotropic rotor of articulated blades (scalars, SI): ``n_blades`` (>= 3, a float so
    that the pytree is differentiable), blade ``mass`` kg, ``first_moment`` S_b kg m and
    ``inertia`` I_b kg m^2 about the lag hinge, hinge ``offset`` e m from the shaft,
    ``lag_stiffness`` N m/rad, ``lag_damping`` N m s/rad."""

    n_blades: float
    mass: float
    first_moment: float
    inertia: float
    offset: float
    lag_stiffness: float = 0.0
    lag_damping: float = 0.0


class Support(NamedTuple):
    """Support with ``n`` generalised coordinates: ``mass``, ``damping``, ``stiffness``
    (n, n) without the blades, and ``hub`` (2, n): the hub's in-plane displacement (m) along
    the fixed in-plane axes (a1, a2), the rotor turning from a1 towards a2."""

    mass: jnp.ndarray
    damping: jnp.ndarray
    stiffness: jnp.ndarray
    hub: jnp.ndarray


class GroundResonanceModel(NamedTuple):
    """The support and the rotor: the pytree that :func:`unstable_range` differentiates."""

    support: Support
    rotor: Rotor


def _as_float(gr):
    return jax.tree_util.tree_map(lambda a: jnp.asarray(a, dtype=float), gr)


def _np(gr):
    return jax.tree_util.tree_map(lambda a: np.asarray(a, dtype=float), gr)


def coleman_matrices(Omega, gr: GroundResonanceModel, xp=jnp):
    """Fixed-frame ``(M, C, K)`` (n + 2 square) of the coordinates ``(q, zeta_c, zeta_s)``
    at rotor speed ``Omega`` rad/s (module docstring); ``xp``: ``jax.numpy`` or ``numpy``."""
    s, r = gr.support, gr.rotor
    N, S, I = r.n_blades, r.first_moment, r.inertia
    Phi = s.hub
    Jm = xp.asarray(_J)
    one = xp.eye(2)
    Mqz = 0.5 * N * S * (Phi.T @ Jm)
    M = xp.block([[s.mass + N * r.mass * (Phi.T @ Phi), Mqz], [Mqz.T, 0.5 * N * I * one]])
    n = Phi.shape[1]
    Z = xp.zeros((n, 2))
    C = xp.block([[s.damping, Z], [Z.T, 0.5 * N * (r.lag_damping * one + 2.0 * I * Omega * Jm.T)]])
    Kz = r.lag_stiffness + (r.offset * S - I) * Omega**2
    K = xp.block([[s.stiffness, Z], [Z.T, 0.5 * N * (Kz * one + r.lag_damping * Omega * Jm.T)]])
    return M, C, K


def state_matrix(Omega, gr: GroundResonanceModel, xp=jnp):
    """First-order matrix ``A`` (2(n+2) square) of ``(x, x')``: ``d/dt (x, x') = A (x, x')``."""
    M, C, K = coleman_matrices(Omega, gr, xp)
    m = M.shape[0]
    MinvK = xp.linalg.solve(M, K)
    MinvC = xp.linalg.solve(M, C)
    return xp.block([[xp.zeros((m, m)), xp.eye(m)], [-MinvK, -MinvC]])


def eigenvalues(Omega, gr: GroundResonanceModel):
    """Eigenvalues (1/s, complex, numpy) of the Coleman system at ``Omega`` rad/s: growth
    rate (real part) and fixed-frame frequency (imaginary part, rad/s)."""
    return np.linalg.eigvals(state_matrix(float(Omega), _np(gr), np))


def _state_matrices(speeds, g):
    """``A`` (len(speeds), 2m, 2m) (numpy): ``C`` and ``K`` are polynomials of degree 1 and
    2 in ``Omega``, so three evaluations give them all."""
    M, C0, K0 = coleman_matrices(0.0, g, np)
    _, Cp, Kp = coleman_matrices(1.0, g, np)
    _, _, Km = coleman_matrices(-1.0, g, np)
    C1, K1, K2 = Cp - C0, 0.5 * (Kp - Km), 0.5 * (Kp + Km) - K0
    Om = np.asarray(speeds, float)[:, None, None]
    m = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.zeros((Om.shape[0], 2 * m, 2 * m))
    A[:, :m, m:] = np.eye(m)
    A[:, m:, :m] = -Minv @ (K0 + Om * K1 + Om**2 * K2)
    A[:, m:, m:] = -Minv @ (C0 + Om * C1)
    return A


@jax.custom_jvp
def _max_real(Omega, gr):
    return jnp.asarray(eigenvalues(Omega, gr).real.max())


@_max_real.defjvp
def _max_real_jvp(primals, tangents):
    Omega, gr = primals
    A = state_matrix(float(Omega), _np(gr), np)
    lam, V = np.linalg.eig(A)
    k = int(np.argmax(lam.real))
    v = V[:, k]
    lamL, W = np.linalg.eig(A.T)
    w = W[:, int(np.argmin(np.abs(lamL - lam[k])))]  # left eigenvector: w^T A = lam w^T

    def quotient(Om, g):
        return jnp.real(w @ state_matrix(Om, g) @ v / (w @ v))

    _, dot = jax.jvp(quotient, (jnp.asarray(Omega, float), _as_float(gr)), tangents)
    return jnp.asarray(lam[k].real), dot


def max_real_part(Omega, gr: GroundResonanceModel):
    """Largest real part (1/s) of the eigenvalues at ``Omega`` rad/s: > 0 unstable.
    Differentiable in ``Omega`` and ``gr`` (eigenvalue perturbation of the dominant mode;
    not under ``jax.jit``)."""
    return _max_real(jnp.asarray(Omega, dtype=float), _as_float(gr))


def unstable_frequency(Omega, gr: GroundResonanceModel):
    """``(growth rate 1/s, fixed-frame frequency rad/s)`` of the least stable mode."""
    lam = eigenvalues(Omega, gr)
    k = int(np.argmax(lam.real))
    return float(lam[k].real), float(abs(lam[k].imag))


def hub_frequencies(gr: GroundResonanceModel):
    """Natural frequencies (rad/s, numpy) of the support condensed statically on the hub's
    in-plane translations, the blades' mass at the hub (the non-rotating in-plane hub
    modes; they set the default scan range of :func:`unstable_range`)."""
    g = _np(gr)
    s = g.support
    X = np.linalg.solve(s.stiffness, s.hub.T)
    Kh = np.linalg.inv(s.hub @ X)
    Psi = X @ Kh
    Mh = Psi.T @ s.mass @ Psi + g.rotor.n_blades * g.rotor.mass * np.eye(2)
    return np.sort(np.sqrt(np.abs(np.linalg.eigvals(np.linalg.solve(Mh, Kh)))))


def _undamped(g):
    return not (np.any(g.support.damping != 0.0) or g.rotor.lag_damping != 0.0)


def _upper(Omega, g):
    lam = eigenvalues(Omega, g)
    lam = lam[lam.imag > 0]
    return lam[np.argsort(lam.imag)]


def _pair(Omega, g, w_ref):
    """The adjacent (in frequency) eigenvalue pair whose mean frequency is nearest
    ``w_ref``: ``(indicator -((la - lb)/2)^2, mean frequency)``."""
    lam = _upper(Omega, g)
    mid = 0.5 * (lam[1:].imag + lam[:-1].imag)
    j = int(np.argmin(np.abs(mid - w_ref)))
    d = 0.5 * (lam[j] - lam[j + 1])
    return float(-(d * d).real), float(mid[j])


def _indicator(Omega, g, w_ref, undamped):
    if undamped:
        return _pair(Omega, g, w_ref)[0]
    return float(eigenvalues(Omega, g).real.max())


def _refine(g, a, b, w_ref, undamped, xtol):
    """Root of the indicator between ``a`` and ``b`` (signs differ); returns
    ``(Omega*, omega*)``."""
    from scipy.optimize import brentq

    f = lambda Om: _indicator(Om, g, w_ref, undamped)  # noqa: E731
    fa, fb = f(a), f(b)
    if fa == 0.0:
        root = a
    elif fb == 0.0:
        root = b
    else:
        root = brentq(f, a, b, xtol=xtol, rtol=4 * np.finfo(float).eps, maxiter=200)
    if undamped:
        return root, _pair(root, g, w_ref)[1]
    return root, unstable_frequency(root, g)[1]


@jax.jit
def _q_undamped(Om, gr, v, w):
    M, C, K = coleman_matrices(Om, gr)
    return jnp.real(v.conj() @ ((K - w**2 * M + 1j * w * C) @ v))


@jax.jit
def _q_damped(Om, gr, v, wl):
    return jnp.real(wl @ state_matrix(Om, gr) @ v / (wl @ v))


def _boundary_sensitivity(g, Omega, w, undamped):
    """``(q, vectors)``: a real function ``q(Omega, gr, *vectors)`` with frozen modal vectors
    whose first derivatives are those of the boundary condition (``mu`` or ``sigma``) at the
    boundary point."""
    if undamped:
        M, C, K = coleman_matrices(Omega, g, np)
        H = K - w**2 * M + 1j * w * C
        H = 0.5 * (H + H.conj().T)
        mu, V = np.linalg.eigh(H)
        return _q_undamped, (jnp.asarray(V[:, int(np.argmin(np.abs(mu)))]), jnp.asarray(w))
    A = state_matrix(Omega, g, np)
    lam, V = np.linalg.eig(A)
    k = int(np.argmin(np.abs(lam - 1j * w)))
    lamL, W = np.linalg.eig(A.T)
    return _q_damped, (jnp.asarray(V[:, k]), jnp.asarray(W[:, int(np.argmin(np.abs(lamL - lam[k])))]))


_dq_dOmega = {f: jax.jit(jax.grad(f, 0)) for f in (_q_undamped, _q_damped)}


def _solve_range(g, cfg):
    """Scan and refine (numpy): ``(lo, w_lo, hi, w_hi, peak, undamped)``."""
    Omega_max, around, n_scan, tol = cfg
    if g.rotor.n_blades < 3:
        raise ValueError(f"the Coleman transformation needs N >= 3 blades, got {g.rotor.n_blades}")
    und = _undamped(g)
    w_hub = hub_frequencies(g)
    if Omega_max is None:
        Omega_max = 4.0 * float(w_hub.max())
    speeds = np.linspace(Omega_max / n_scan, Omega_max, n_scan)
    lams = np.linalg.eigvals(_state_matrices(speeds, g))
    if tol is None:
        tol = 1e-6 * float(w_hub.max()) if und else 0.0
    sig = np.array([lam.real.max() for lam in lams])
    unst = sig > tol
    if not unst.any():
        raise ValueError(f"no unstable speed up to {Omega_max:.4g} rad/s (max growth rate {sig.max():.3g} 1/s)")
    if around is not None:
        i = int(np.argmin(np.abs(speeds - around)))
        if not unst[i]:
            raise ValueError(f"{around} rad/s is not in an unstable range (growth rate {sig[i]:.3g} 1/s)")
    else:
        i = int(np.argmax(unst))
    i0 = i
    while i0 > 0 and unst[i0 - 1]:
        i0 -= 1
    i1 = i
    while i1 < n_scan - 1 and unst[i1 + 1]:
        i1 += 1

    def side(i_in, i_out):
        lam = lams[i_in]
        w_ref = float(abs(lam[np.argmax(lam.real)].imag))
        a = speeds[i_out] if i_out >= 0 else 1e-3 * speeds[0]
        if i_out < 0 and eigenvalues(a, g).real.max() > tol:
            return 0.0, np.nan  # unstable down to rest
        a, b = sorted((a, speeds[i_in]))
        return _refine(g, a, b, w_ref, und, 1e-13 * b)

    lo, w_lo = side(i0, i0 - 1)
    hi, w_hi = (np.inf, np.nan) if i1 == n_scan - 1 else side(i1, i1 + 1)
    return lo, w_lo, hi, w_hi, float(sig[i0:i1 + 1].max()), und


@partial(jax.custom_jvp, nondiff_argnums=(1,))
def _range(gr, cfg):
    lo, w_lo, hi, w_hi, peak, _ = _solve_range(_np(gr), cfg)
    return jnp.array([lo, hi, w_lo, w_hi, peak])


@_range.defjvp
def _range_jvp(cfg, primals, tangents):
    (gr,), (dgr,) = primals, tangents
    g = _np(gr)
    lo, w_lo, hi, w_hi, peak, und = _solve_range(g, cfg)
    if und:
        for A in (g.support.mass, g.support.stiffness):
            if np.abs(A - A.T).max() > 1e-9 * np.abs(A).max():
                raise ValueError("unstable_range: derivatives of a coalescence point need a symmetric support "
                                 "mass and stiffness (use reduction='guyan')")
    gf = _as_float(gr)
    dots = []
    for Om, w in ((lo, w_lo), (hi, w_hi)):
        if not np.isfinite(Om) or Om == 0.0:
            dots.append(jnp.zeros(()))
            continue
        q, vecs = _boundary_sensitivity(g, Om, w, und)
        q_Om = _dq_dOmega[q](jnp.asarray(Om), gf, *vecs)
        _, q_dot = jax.jvp(lambda gg: q(jnp.asarray(Om), gg, *vecs), (gf,), (dgr,))
        dots.append(-q_dot / q_Om)
    z = jnp.zeros(())
    return jnp.array([lo, hi, w_lo, w_hi, peak]), jnp.stack([dots[0], dots[1], z, z, z])


class UnstableRange(NamedTuple):
    """``lo``, ``hi``: boundary speeds rad/s (jnp scalars, differentiable; ``lo = 0``,
    ``hi = inf`` for a range open at either end of the scan); ``frequency_lo``, ``frequency_hi``:
    the fixed-frame frequency (rad/s) of the coalescing / crossing mode at each boundary,
    and ``peak``: the largest growth rate (1/s) on the scan inside the range (these three
    carry no derivative: zero tangents)."""

    lo: jnp.ndarray
    hi: jnp.ndarray
    frequency_lo: jnp.ndarray
    frequency_hi: jnp.ndarray
    peak: jnp.ndarray


def unstable_range(gr: GroundResonanceModel, Omega_max=None, around=None, n_scan=400, tol=None) -> UnstableRange:
    """Rotor speeds ``(Omega_lo, Omega_hi)`` (rad/s) bounding the unstable range of ``gr``.

    The speeds ``(0, Omega_max]`` (default 4 times the highest of :func:`hub_frequencies`)
    are scanned at ``n_scan`` points for ``max Re lambda > tol`` (1/s; default ``1e-6`` of
    the highest hub frequency without damping, 0 with damping); the range is the first one found, or the
    one containing ``around`` (rad/s).  Each boundary is then found by Brent's method
    between its scan neighbours (to ~1e-13 relative): the coalescence point without damping,
    the zero crossing of ``max Re lambda`` with damping.  ``lo``/``hi`` are
    differentiable with respect to ``gr`` (implicit function theorem, module docstring;
    forward and reverse mode, not under ``jax.jit``).  No unstable speed raises
    ``ValueError``; a range still unstable at ``1e-3`` of the first scan speed has
    ``lo = 0`` (support damping without lag damping destabilises the regressing lag mode
    of a soft in-plane rotor at every speed, weakly at low speed), one still open at
    ``Omega_max`` has ``hi = inf`` (both with zero derivative).
    """
    cfg = (None if Omega_max is None else float(Omega_max), None if around is None else float(around), int(n_scan),
           None if tol is None else float(tol))
    out = _range(_as_float(gr), cfg)
    return UnstableRange(*(out[i] for i in range(5)))


# -- from a jfvbeam model ----------------------------------------------------------------

@dataclass(eq=False)
class SupportReduction:
    """Static data of the support taken out of a jfvbeam model (numpy, never traced):
    ``q`` the support's free node dofs, ``T`` (len(q), r) the null-space basis of its
    joint constraints (and the hub spin lock), ``Phi`` (2, r) the hub's in-plane
    translations in those coordinates, ``axes`` (2, 3) the fixed in-plane axes (global)."""

    model: object
    q: np.ndarray
    T: np.ndarray
    Phi: np.ndarray
    axes: np.ndarray
    _fn: dict = field(default_factory=dict, repr=False)


def _in_plane_axes(shaft):
    a = np.asarray(shaft, dtype=float)
    a = a / np.linalg.norm(a)
    t = np.eye(3)[int(np.argmin(np.abs(a)))]
    a1 = t - (t @ a) * a
    a1 /= np.linalg.norm(a1)
    return np.stack([a1, np.cross(a, a1)])  # a1 x a2 = shaft: the rotor turns from a1 to a2


def prepare_support(model, params, hub, rotor_nodes, shaft=(1.0, 0.0, 0.0), axes=None) -> SupportReduction:
    """:class:`SupportReduction` of ``model`` without the nodes ``rotor_nodes`` (ids) and the
    joints that touch them; ``hub``: the hub node id, free to spin about ``shaft``
    (global); ``axes`` (2, 3) in-plane axes with ``a1 x a2`` along ``shaft`` (default: a
    right-handed pair, for a shaft along x: (y, z))."""
    from .modal import linearize

    shaft = np.asarray(shaft, float) / np.linalg.norm(shaft)
    axes = _in_plane_axes(shaft) if axes is None else np.asarray(axes, float)
    if np.cross(axes[0], axes[1]) @ shaft <= 0:
        raise ValueError("axes: a1 x a2 must point along the shaft (the rotor turns from a1 to a2)")
    excl = {model.node(n) for n in rotor_nodes}
    nodes = [i for i in range(model.n_nodes) if i not in excl and i not in set(model.clamped_nodes.tolist())]
    q = np.concatenate([6 * i + np.arange(6) for i in nodes])
    istracer = lambda a: isinstance(a, jax.core.Tracer)  # noqa: E731
    if any(istracer(a) for a in jax.tree_util.tree_leaves((params.nodes, params.joints))):
        raise ValueError("prepare_support: the constraint null space needs concrete positions, orientations and "
                         "joint data (derivatives with respect to the geometry are not supported)")
    # the constraint rows depend on the geometry only: traced stiffness or mass leaves are replaced by ones
    pc = jax.tree_util.tree_map(lambda a: jnp.ones(a.shape, a.dtype) if istracer(a) else a, params)
    _, _, K = (np.asarray(a) for a in jax.jit(lambda p: linearize(model, p))(pc))
    n6 = 6 * model.n_nodes
    Bm = K[n6:, :n6]
    other = np.setdiff1d(np.arange(n6), q)
    scale = np.abs(Bm).max(axis=1, keepdims=True)
    touches = np.any(np.abs(Bm[:, other]) > 1e-12 * scale, axis=1)  # rows of joints on the rotor (or clamps)
    B = Bm[np.ix_(~touches, q)]
    ih = model.node(hub)
    spin = np.zeros(q.size)
    for d in range(3):
        spin[np.flatnonzero(q == 6 * ih + 3 + d)] = shaft[d]
    B = np.vstack([B, spin])
    _, sv, Vt = np.linalg.svd(B)
    rank = int(np.sum(sv > 1e-10 * sv.max()))
    T = Vt[rank:].T
    pos = [np.flatnonzero(q == 6 * ih + d)[0] for d in range(3)]
    Phi = axes @ T[pos]
    return SupportReduction(model, q, T, Phi, axes)


def support_from_model(red: SupportReduction, params, reduction="guyan") -> Support:
    """:class:`Support` of the prepared structure at ``params`` (pure jnp, jitted per
    reduction): ``"guyan"`` static condensation on the hub's in-plane translations
    (``K_s = (Phi K^-1 Phi^T)^-1``, shapes ``Psi = K^-1 Phi^T K_s``, ``M_s = Psi^T M Psi``,
    ``C_s = Psi^T C Psi``; the 2x2 matrices symmetrised: the antisymmetric part of the
    finite-volume stiffness condenses to ~1e-13 of it) or ``"none"`` (all coordinates)."""
    if reduction not in ("guyan", "none"):
        raise ValueError(f"reduction must be 'guyan' or 'none', got {reduction!r}")
    fn = red._fn.get(reduction)
    if fn is None:
        from .modal import linearize

        model, q, T, Phi = red.model, red.q, jnp.asarray(red.T), jnp.asarray(red.Phi)

        def build(p):  # no reference to red: red._fn holds this function
            M, C, K = linearize(model, p)
            Mr, Cr, Kr = (T.T @ A[jnp.ix_(q, q)] @ T for A in (M, C, K))
            if reduction == "none":
                return Support(Mr, Cr, Kr, Phi)
            X = jnp.linalg.solve(Kr, Phi.T)
            Ks = jnp.linalg.inv(Phi @ X)
            Psi = X @ Ks
            sym = lambda A: 0.5 * (A + A.T)  # noqa: E731
            return Support(sym(Psi.T @ Mr @ Psi), sym(Psi.T @ Cr @ Psi), sym(Ks), jnp.eye(2))

        fn = red._fn[reduction] = jax.jit(build)
    return fn(params)


def rotor_from_bodies(model, params, hub, blade_roots, shaft=(1.0, 0.0, 0.0), lag_stiffness=0.0,
                      lag_damping=0.0) -> Rotor:
    """:class:`Rotor` from the rigid bodies on the blade nodes ``blade_roots`` (the lag
    hinge at each node, lag axis along ``shaft``): mass, first moment along the radial
    direction, inertia about the lag axis, hinge offset from the shaft through the hub
    node (pure jnp in ``params``; the blades must be alike, checked when concrete)."""
    key = ("ground_resonance_rotor", hub, tuple(blade_roots), tuple(np.asarray(shaft, float).tolist()))

    def build(model):
        a = jnp.asarray(shaft, float) / np.linalg.norm(shaft)
        bn = list(np.asarray(model.body_nodes))
        nodes = [model.node(r) for r in blade_roots]
        bodies = [bn.index(i) for i in nodes]

        def values(p):
            x = p.nodes.position
            out = []
            for i, k in zip(nodes, bodies):
                R = p.nodes.orientation[i]
                r = x[i] - x[model.node(hub)]
                r = r - (r @ a) * a
                e = jnp.linalg.norm(r)
                d = R.T @ (r / e)  # radial direction, node frame
                al = R.T @ a  # lag axis, node frame
                out.append(jnp.stack([p.bodies.mass[k], p.bodies.S[k] @ d, al @ p.bodies.J[k] @ al, e]))
            return jnp.stack(out)

        return jax.jit(values)

    vals = model.cached(key, build)(params)
    if not isinstance(vals, jax.core.Tracer):
        v = np.asarray(vals)
        if np.max(np.abs(v - v[0])) > 1e-9 * np.abs(v[0]).max():
            raise ValueError(f"rotor_from_bodies: the blades are not alike: {v}")
    m, S, I, e = (vals[0, j] for j in range(4))
    return Rotor(jnp.asarray(float(len(blade_roots))), m, S, I, e, jnp.asarray(lag_stiffness, float),
                 jnp.asarray(lag_damping, float))


def windmill_support(model, ids, params):
    """:class:`SupportReduction` of the windmill of :mod:`jfvbeam.examples.windmill`
    (cached on the model)."""
    return model.cached("ground_resonance_support",
                        lambda mv: prepare_support(mv, params, ids["hub"], ids["blade_roots"]))


def from_windmill(model, params, ids, lag_stiffness=0.0, lag_damping=0.0, reduction="guyan") -> GroundResonanceModel:
    """:class:`GroundResonanceModel` of a rigid-blade windmill ``(model, params, ids)`` from
    :func:`jfvbeam.examples.windmill.build_windmill`: the tower, fairing and hub as support
    (in-plane axes y, z; the rotor turns about +x), the blade bodies as rotor; pure jnp in
    ``params`` (tower section stiffness, hub and tower-top masses, blade inertia ...)."""
    if ids.get("blades") != "rigid":
        raise ValueError("from_windmill: the Coleman model takes rigid blades (build_windmill('rigid', ...))")
    red = windmill_support(model, ids, params)
    sup = support_from_model(red, params, reduction)
    rot = rotor_from_bodies(model, params, ids["hub"], ids["blade_roots"], lag_stiffness=lag_stiffness,
                            lag_damping=lag_damping)
    return GroundResonanceModel(sup, rot)


def scale_beam_stiffness(model, params, beams, scale, entries=None):
    """``params`` with the section stiffness of the beams ``beams`` (ids) times ``scale``
    (all 6x6 entries, or only the rows/columns ``entries``: e.g. ``(4, 5)`` for the bending
    stiffnesses EI2, EI3, whose coupling terms are then scaled by sqrt(scale)); damping
    laws unchanged."""
    sel = np.zeros(model.n_beams, bool)
    sel[[model.beam(b) for b in beams]] = True
    f = jnp.ones(6) if entries is None else jnp.ones(6).at[np.asarray(entries)].set(jnp.sqrt(scale))
    F = scale * jnp.ones((6, 6)) if entries is None else jnp.outer(f, f)
    fac = jnp.where(jnp.asarray(sel)[:, None, None, None], F, 1.0)  # (E, 1, 6, 6)
    return params._replace(beams=params.beams._replace(stiffness=params.beams.stiffness * fac))

"""Cantilever with a fully coupled (anisotropic) 6x6 section law under an arbitrary end load.

Exact solution by direct integration, independent of the FV machinery: the beam is
statically determinate, so the internal forces are known from equilibrium (linear setting,
initial geometry along global x, length L, tip force F and couple C):

    T(s) = F,    M(s) = C + (r_tip - r(s)) x F = C + (L - s) e1 x F        (global)

in the section frame R_s: theta~ = R_s^T (T, M); strains psi~ = D^-1 theta~; back in the
global frame eps = R_s eps~, kappa = R_s kappa~.  With the linear strains
eps = u' + e1 x phi (i.e. u' = eps + phi x e1) and kappa = phi':

    phi(s) = int_0^s kappa dt,    u(s) = int_0^s (eps + phi x e1) dt

(Gauss-Legendre quadrature in numpy; the integrands are polynomials of degree <= 2, so the
quadrature is exact).  The FV beam reproduces the nodal values exactly for any D: the exact
u is cubic and phi quadratic in s, and the strains of their parabolic interpolants are exact
at xi = -+1/sqrt(3).  Section frames other than the global axes are exercised by turning the
node frames of one cantilever about e1.
"""

import numpy as np
import pytest

import jfvbeam as jf

L = 1.3
# (n_elements, angle of the section frame about e1)
CANTILEVERS = ((1, 0.0), (2, 0.0), (3, 0.7))
F_TIP = np.array([150.0, -40.0, 55.0])
C_TIP = np.array([6.0, -25.0, 18.0])


def coupled_law(seed=7):
    """Random SPD, fully coupled 6x6 law with physical magnitudes on the diagonal:
    D = W K W, W = diag(sqrt(EA, GA2, GA3, GJ, EI2, EI3)), K a random correlation matrix
    (Q diag(lam) Q^T scaled to a unit diagonal, lam in [0.15, 2])."""
    rng = np.random.default_rng(seed)
    d = np.array([5.0e6, 8.0e5, 6.0e5, 4.0e3, 9.0e3, 6.0e3])
    Q, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    K = Q @ np.diag(rng.uniform(0.15, 2.0, 6)) @ Q.T
    s = 1 / np.sqrt(np.diag(K))
    K = s[:, None] * K * s[None, :]
    W = np.diag(np.sqrt(d))
    D = W @ K @ W
    D = 0.5 * (D + D.T)
    return D, K


def Rx(b):
    c, s = np.cos(b), np.sin(b)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def exact_solution(D, Rs, s_nodes, s_eval):
    """Nodal displacements / rotations and section quantities by quadrature (module docstring)."""
    e1 = np.array([1.0, 0, 0])
    Dinv = np.linalg.inv(D)

    def strains_global(t):
        t = np.atleast_1d(t)
        M = C_TIP + np.cross((L - t)[:, None] * e1, F_TIP)
        th_loc = np.concatenate([np.broadcast_to(Rs.T @ F_TIP, M.shape), M @ Rs], 1)  # R^T v = v R
        psi = th_loc @ Dinv.T
        return psi[:, :3] @ Rs.T, psi[:, 3:] @ Rs.T, th_loc, psi

    gx, gw = np.polynomial.legendre.leggauss(8)

    def integral(f, a, b):
        t = 0.5 * (a + b) + 0.5 * (b - a) * gx
        return 0.5 * (b - a) * np.einsum("q,q...->...", gw, f(t))

    phi = lambda t: np.stack([integral(lambda tt: strains_global(tt)[1], 0.0, ti) for ti in np.atleast_1d(t)])
    u = lambda t: np.stack([integral(lambda tt: strains_global(tt)[0] + np.cross(phi(tt), e1), 0.0, ti)
                            for ti in np.atleast_1d(t)])
    _, _, th_loc, psi = strains_global(s_eval.ravel())
    return u(s_nodes), phi(s_nodes), th_loc.reshape(s_eval.shape + (6,)), psi.reshape(s_eval.shape + (6,))


@pytest.fixture(scope="module")
def setup():
    D, K = coupled_law()
    b = jf.ModelBuilder()
    ids = {}
    for k, (n, beta) in enumerate(CANTILEVERS):
        z = 0.2 * k
        ids[n] = b.add_beam_line(("c", n), (0, 0, z), (L, 0, z), n, jf.Section(D), orientation=Rx(beta))
        b.add_clamp(ids[n][0])
        b.add_force(ids[n][-1], force=F_TIP, couple=C_TIP)
    model, params = b.build()
    return D, K, model, params, ids, jf.solve_linear_static(model, params)


def test_law_is_fully_coupled_and_spd(setup):
    D, K, *_ = setup
    off = np.abs(K - np.diag(np.diag(K)))
    assert off[np.triu_indices(6, 1)].min() > 1e-3 and off.max() > 0.3  # every pair coupled
    assert np.linalg.eigvalsh(D).min() > 0


@pytest.mark.parametrize("n,beta", CANTILEVERS)
def test_nodal_values_exact(setup, n, beta):
    D, K, model, params, ids, sol = setup
    idx = [model.node(i) for i in ids[n]]
    s_nodes = np.linspace(0, L, 2 * n + 1)
    xi = np.array([-1.0, 1.0]) / np.sqrt(3)
    s_eval = (L / n) * (np.arange(n)[:, None] + 0.5 * (1 + xi[None, :]))
    u_ex, phi_ex, th_ex, psi_ex = exact_solution(D, Rx(beta), s_nodes, s_eval)
    scale = max(np.abs(u_ex).max(), L * np.abs(phi_ex).max())
    du = np.abs(sol.displacement[idx] - u_ex).max() / scale
    dphi = np.abs(sol.rotation_vector[idx] - phi_ex).max() * L / scale
    print(f"\nN={n}, section frame turned {beta} rad: relative nodal errors u {du:.2e}, phi {dphi:.2e}")
    # exact formulation: round-off only (observed ~1e-14)
    assert du < 1e-12 and dphi < 1e-12
    # the coupling matters: a diagonal law with the same diagonal gives a clearly different answer
    u_diag, _, _, _ = exact_solution(np.diag(np.diag(D)), Rx(beta), s_nodes, s_eval)
    assert np.abs(u_diag - u_ex).max() > 0.05 * scale

    e = [model.beam((("c", n), "beam", j)) for j in range(n)]
    sec = sol.sections
    np.testing.assert_allclose(sec.frame[e], np.broadcast_to(Rx(beta), (n, 2, 3, 3)), rtol=0, atol=1e-15)
    fs = np.abs(F_TIP).max() + np.abs(C_TIP).max() / L
    # round-off of D times the strains (observed 1e-12 to 2e-12 of fs, depending on the XLA
    # code generation): 1e-11 of the load scale
    np.testing.assert_allclose(sec.force_local[e], th_ex[..., :3], rtol=0, atol=1e-11 * fs)
    np.testing.assert_allclose(sec.moment_local[e], th_ex[..., 3:], rtol=0, atol=1e-11 * fs * L)
    np.testing.assert_allclose(sec.force[e], np.broadcast_to(F_TIP, (n, 2, 3)), rtol=0, atol=1e-11 * fs)
    np.testing.assert_allclose(sec.strain[e], psi_ex, rtol=0, atol=1e-12 * np.abs(psi_ex).max())
    r = sol.reactions[ids[n][0]]
    np.testing.assert_allclose(r, -np.concatenate([F_TIP, C_TIP + np.cross([L, 0, 0], F_TIP)]), rtol=0,
                               atol=1e-11 * fs * L)

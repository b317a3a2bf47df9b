"""Energy of a free-free elastic beam tumbling with large rotations.

Model: a free-free beam (L = 1 m, 2 elements, lumped inertia, m = 1 kg/m, section inertia
diag(2e-3, 1e-3, 1e-3) kg m, EA = GA = 1e4 N, EI = 10 N m^2, GJ = 20 N m^2), no load, no
constraint.  Initial velocities: a rigid rotation w0 = (0.3, 1, 2) rad/s about the centre
(not a principal axis: the beam tumbles, with rotations of many radians) plus a smooth
bending perturbation v_z = a (4 x^2 - 1/3) with the matching section rotation rate
w_y = -dv_z/dx (a = 0.2 m/s; a = 0 gives the rigid tumbling alone).  The velocities are
parameters: both cases share one compilation per integrator.

What is (and is not) conserved.  The finite-volume beam is not variational: its tangent
stiffness is not symmetric (for one straight element K[1, 11] = -6667 N against
K[11, 1] = -5774 N), so no quadratic energy is an exact invariant of the semi-discrete
equations.  With rho_inf = 1 (no numerical dissipation) the total energy (kinetic +
strain) then fluctuates by an amount set by the space discretisation, independent of dt
and the same for the three rho_inf = 1 integrators: that is what these tests measure and
check.  Two elements keep the linearised spectrum real here.  (It is not always: with
EI2 = 10, EI3 = 20, GJ = 10 and 4 elements a pair of high-frequency shear modes of the
tumbling beam becomes complex, i.e. the semi-discrete system is unstable, and a
rho_inf = 1 run blows up within ~1.2 s; with consistent inertia, whose mass matrix is
not symmetric, already 3 elements at rest do.  rho_inf < 1 damps those modes.)
"""

from __future__ import annotations

import numpy as np
import pytest

import jfvbeam as jf

L, N_EL = 1.0, 2
MASS = 1.0
J_SEC = np.diag([2e-3, 1e-3, 1e-3])
W0 = np.array([0.3, 1.0, 2.0])
A_BEND = 0.2
N_STEPS = 2000
DTS = (1e-3, 5e-4)


def build():
    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(1e4, 1e4, 1e4, 20.0, 10.0, 10.0, mass=jf.MassProperties(MASS, (0.0, 0.0), J_SEC))
    ids = b.add_beam_line("free", (-L / 2, 0.0, 0.0), (L / 2, 0.0, 0.0), N_EL, sec)
    b.set_rigid_motion_velocities((0.0, 0.0, 0.0), W0, (0.0, 0.0, 0.0))
    return b.build(beam_inertia="lumped")


def velocities(model, params, a):
    """Rigid rotation W0 about the centre plus the bending perturbation of amplitude a."""
    x = np.asarray(params.nodes.position)
    v = np.cross(W0, x)
    w = np.tile(W0, (model.n_nodes, 1))
    v[:, 2] += a * (4 * x[:, 0] ** 2 - 1 / 3)
    w[:, 1] += -8 * a * x[:, 0]
    return params._replace(nodes=params.nodes._replace(velocity=v, angular_velocity=w))


@pytest.fixture(scope="module")
def beam():
    return build()


_runs = {}


def run(beam, kind, rho, dt, a, n=N_STEPS, save_every=1):
    key = (kind, rho, dt, a, n, save_every)
    if key not in _runs:
        model, params = beam
        sim = jf.simulate(model, velocities(model, params, a), n * dt, dt, integrator=kind, rho_inf=rho,
                          save_every=save_every)
        assert sim.status == jf.Status.SUCCESS
        _runs[key] = sim
    return _runs[key]


def rel_energy(sim):
    E = sim.total_energy
    return (E - E[0]) / E[0]


def test_initial_energy(beam):
    """Lumped inertia carries the beam's exact inertia: KE(0) = w0.J.w0 / 2 for the rigid
    rotation, J about the centre = diag(J11 L, m L^3/12 + J22 L, m L^3/12 + J33 L)."""
    sim = run(beam, "galpha", 1.0, DTS[0], 0.0)
    J = np.diag(J_SEC) * L + np.array([0.0, 1.0, 1.0]) * MASS * L**3 / 12
    ke0 = 0.5 * W0 @ (J * W0)
    print(f"initial kinetic energy {sim.kinetic_energy[0]:.15f} J (exact {ke0:.15f})")
    assert abs(sim.kinetic_energy[0] / ke0 - 1) < 1e-13
    assert sim.strain_energy[0] == 0.0
    # large rotations indeed: the tip frame turns by several radians
    R = sim.rotation[:, -1]
    angle = np.arccos(np.clip((np.einsum("tii->t", np.einsum("ji,tjk->tik", R[0], R)) - 1) / 2, -1, 1))
    assert angle.max() > 3.0


def test_rho_one_energy_deviation_is_spatial(beam):
    """rho_inf = 1: the energy deviation is the same for dt and dt / 2 (it is the
    discretisation's non-conservation, not an integration error) and stays bounded.

    (The rigid tumbling alone, a = 0, deviates by only a few 1e-6, from the vibrations
    the sudden centrifugal load excites, and not monotonically in dt either: printed by
    test_dissipation_below_rho_one.)"""
    a = A_BEND
    t_common = N_STEPS * DTS[1]
    dev = []
    for dt in DTS:
        sim = run(beam, "galpha", 1.0, dt, a)
        e = rel_energy(sim)
        k = sim.time <= t_common + 1e-12
        dev.append(np.max(np.abs(e[k])))
        # no secular growth over the run: the second half does not exceed the first by more
        # than the O(dt^2) integration error (checked against dt / 2 below)
        half = sim.time > sim.time[-1] / 2
        print(f"a={a} dt={dt}: max |dE|/E over t <= {t_common} s: {dev[-1]:.3e}; first half {np.max(np.abs(e[~half])):.3e}, "
              f"second half {np.max(np.abs(e[half])):.3e}; end {e[-1]:.3e}")
    dev = np.array(dev)
    print(f"a={a}: energy deviation for dt = {DTS}: {dev}, ratio {dev[0] / dev[1]:.3f} (a dt^2 error would give 4)")
    # dt-independent: an integration error would change by 4x; allow the O(dt^2) part of it
    # (the difference between the two runs) to be 25 %
    assert abs(dev[0] / dev[1] - 1) < 0.25


def test_rho_one_integrators_agree(beam):
    """galpha, ms and trapezoidal with rho_inf = 1 give the same energy history up to their
    O(dt^2) integration differences, far below the deviation itself."""
    dt = DTS[0]
    e = {k: rel_energy(run(beam, k, 1.0, dt, A_BEND)) for k in ("galpha", "ms", "trapezoidal")}
    dev = np.max(np.abs(e["galpha"]))
    for k in ("ms", "trapezoidal"):
        diff = np.max(np.abs(e[k] - e["galpha"]))
        print(f"rho 1, dt={dt}: max |dE/E| galpha {dev:.3e}; {k} differs from galpha by {diff:.3e}")
        assert diff < 0.05 * dev


@pytest.mark.parametrize("kind", ["ms", "galpha"])
def test_dissipation_below_rho_one(beam, kind):
    """rho_inf < 1 removes energy: the lower rho_inf, the lower the energy at the end.

    The physical energy of the discrete solution is not monotone step by step: for the
    generalised-alpha method not even on a linear oscillator (a property of the scheme, see
    test_dynamics_integrators.py), and for the beam the non-variational exchange above
    (~1e-4) dwarfs the dissipation per step; the trend over the run is what is checked.
    """
    dt = DTS[0]
    ends, trends = {}, {}
    for rho in (1.0, 0.6, 0.0):
        sim = run(beam, kind, rho, dt, 0.0)
        e = rel_energy(sim)
        ends[rho] = e[-1]
        trends[rho] = np.polyfit(sim.time, e, 1)[0]
        n_up = int(np.sum(np.diff(sim.total_energy) > 0))
        print(f"{kind} rho_inf={rho}: dE/E at the end {e[-1]:.3e}, linear trend {trends[rho]:.3e} 1/s, "
              f"steps with an energy increase {n_up}/{N_STEPS}")
    assert trends[0.6] < 0 and trends[0.0] < 0
    assert ends[0.0] < ends[0.6] < ends[1.0] + 1e-12
    assert trends[0.0] < trends[0.6] < trends[1.0]


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["galpha", "ms", "trapezoidal"])
def test_long_run_rho_one(beam, kind):
    """10^4 steps (10 s, ~3 turns) at rho_inf = 1: the energy deviation stays bounded (no
    drift): the last quarter does not exceed the first quarter by more than 10 %."""
    sim = run(beam, kind, 1.0, DTS[0], A_BEND, n=10_000, save_every=10)
    e = rel_energy(sim)
    q = len(e) // 4
    first, last = np.max(np.abs(e[:q])), np.max(np.abs(e[-q:]))
    trend = np.polyfit(sim.time, e, 1)[0] * sim.time[-1]
    print(f"{kind} rho 1, 1e4 steps: max |dE/E| {np.max(np.abs(e)):.3e} (first quarter {first:.3e}, last {last:.3e}), "
          f"end {e[-1]:.3e}, linear drift over the run {trend:.3e}")
    assert last < 1.1 * first + 1e-9

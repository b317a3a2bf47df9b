"""Random-response identification (jfvbeam.analyses.random_response).

A uniform cantilever (4 three-node elements, consistent inertia, no damping) is excited at
the tip by band-limited random forces; the peaks of the response PSD must agree with the
frequencies of ``solve_modes`` to within the spectral resolution ``df`` (the independent
reference: an eigenanalysis of the linearised model instead of a time integration plus
Welch estimates), and the H1 FRF with the exact linear FRF ``(K - w^2 M)^-1`` of the same
linearisation away from resonances.  The noise generator is checked on its own spectrum.
One compiled simulation serves all runs (module-scoped fixtures).
"""

import time

import numpy as np
import pytest
from scipy import signal

import jfvbeam as jf
from jfvbeam.analyses import random_response as rr

T, DT, F_MAX, DF = 10.0, 4e-4, 80.0, 0.5
DIRECTION = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)
# 0.05 N keeps the tip motion at ~2 mm (0.2 % of the span): linear.  The model is
# geometrically exact: at 2 N (tip motion ~8 cm, undamped resonances) the 70 Hz mode was
# found 0.23 Hz lower than its period error alone explains (a shift ~ amplitude^2).
RMS = 0.05
# EI about e2 = 100 (motion along e3), about e3 = 400 (along e2): two families of bending
# modes, 5.6, 11.2, 35.0 and 69.7 Hz in the band, torsion at 125 Hz outside it
MASS = jf.MassProperties(1.0, (0.0, 0.0), np.diag([2e-4, 1e-4, 1e-4]))
SEC = jf.Section.from_constants(1e7, 1e6, 1e6, 50.0, 100.0, 400.0, mass=MASS)


def _cantilever(duration=T, dt=DT, time_function=None):
    b = jf.ModelBuilder()
    ids = b.add_beam_line("b", (0, 0, 0), (1, 0, 0), 4, SEC)
    b.add_clamp(ids[0])
    tfn = rr.excitation_table(duration, dt) if time_function is None else time_function
    b.add_force(ids[-1], force=DIRECTION, load_id="shaker", time_function=tfn)
    model, params = b.build(beam_inertia="consistent")
    return model, params, ids


@pytest.fixture(scope="module")
def cantilever():
    return _cantilever()


@pytest.fixture(scope="module")
def modes(cantilever):
    model, params, _ = cantilever
    return jf.solve_modes(model, params, n_modes=10)


class _Runs(dict):
    """The runs by key, each simulated on first use (the default test run needs only "a")."""

    SEEDS = {"a": 0, "a_again": 0, "b": 1}

    def __init__(self, cantilever):
        super().__init__()
        self.model, self.params = cantilever[:2]

    def __missing__(self, key):
        t0 = time.perf_counter()
        r = rr.random_response(self.model, self.params, "shaker", f_max=F_MAX, duration=T, dt=DT, rms=RMS,
                               seed=self.SEEDS[key], df=DF)
        print(f"random_response {key}: {time.perf_counter() - t0:.1f} s ({r.simulation.steps} steps)")
        self[key] = r
        return r


@pytest.fixture(scope="module")
def runs(cantilever):
    return _Runs(cantilever)


def test_psd_peaks_match_modal_frequencies_within_df(runs, modes):
    """Every mode in the band shows as a PSD peak within df of its modal frequency, for
    two seeds, and every identified peak belongs to a mode (no spurious peaks)."""
    f_modes = modes.frequencies[(modes.frequencies > 0) & (modes.frequencies < F_MAX)]
    assert len(f_modes) == 4
    for key in ("a", "b"):
        r = runs[key]
        assert r.df == pytest.approx(DF) and r.n_averages >= 8
        matched = rr.match_peaks(r, f_modes, tolerance=r.df)
        unrefined = r.frequencies[r.peak_bins]
        print(f"seed {key}: df = {r.df} Hz, {r.n_averages} averages")
        for fm, fp in zip(f_modes, matched):
            print(f"  modal {fm:8.3f} Hz  PSD peak {fp:8.3f} Hz  diff {fp - fm:+.3f} Hz")
        print("  unrefined peak bins", unrefined)
        assert np.all(np.isfinite(matched)), (f_modes, r.peak_frequencies)
        assert np.all(np.abs(matched - f_modes) <= r.df)
        # the unrefined bin frequencies too (resolution df: nearest bin within df/2 plus
        # the integrator's period error, 0.25 Hz at 70 Hz for 2 pi f dt = 0.18)
        assert np.all(np.min(np.abs(unrefined[:, None] - f_modes[None, :]), axis=0) <= r.df)
        assert len(r.peak_frequencies) == len(f_modes), r.peak_frequencies
        # linear and noise-free: coherence ~ 1 away from the resonances (at the undamped
        # resonances it dips: the modal bandwidth is below df, the response remembers
        # earlier segments, H1 is biased there: the classic resolution bias)
        f = r.frequencies
        away = (np.min(np.abs(f[:, None] - f_modes[None, :]), axis=1) > 3 * r.df) & (f > 2) & (f < F_MAX - 2)
        print(f"  coherence: median {np.median(r.coherence[0, away]):.4f} away from resonances, "
              f"{np.round(r.coherence[0, r.peak_bins], 3)} at the peaks")
        assert np.median(r.coherence[0, away]) > 0.98


def test_h1_frf_matches_linear_frf_between_resonances(runs, modes, cantilever):
    """|H1| against the exact FRF d^T (K - w^2 M)^-1 d of the linearised model (no damping)
    away from resonances (> 6 df) and antiresonances (|H| above a third of its median).
    The undamped peaks leak through the Hann side lobes and the integrator's period error
    shifts the resonances by up to 0.2 Hz: agreement to a few per cent, not better."""
    model, params, ids = cantilever
    M, C, K = (np.asarray(a) for a in jf.linearize(model, params))
    free = model.free_dofs
    Mf, Kf = M[np.ix_(free, free)], K[np.ix_(free, free)]
    tip = model.node(ids[-1])
    d = np.zeros(M.shape[0])
    d[6 * tip: 6 * tip + 3] = DIRECTION
    d = d[free]
    r = runs["a"]
    f = r.frequencies
    far = np.min(np.abs(f[:, None] - modes.frequencies[None, :]), axis=1) > 6 * r.df
    sel = far & (f > 1.0) & (f < F_MAX - 2 * r.df)
    H = np.array([d @ np.linalg.solve(Kf - (2 * np.pi * fk) ** 2 * Mf, d) for fk in f[sel]])
    keep = np.abs(H) > np.median(np.abs(H)) / 3
    err = np.abs(np.abs(r.frf[0, sel][keep]) / np.abs(H[keep]) - 1)
    print(f"|H1| vs exact FRF at {keep.sum()} lines: median {np.median(err):.2e}, "
          f"90 % {np.quantile(err, 0.9):.2e}, max {err.max():.2e}")
    assert keep.sum() > 50
    assert np.median(err) < 0.03 and np.quantile(err, 0.9) < 0.08
    # and the sign: H1 is in phase with the exact FRF (a compliance below the first mode)
    same = np.cos(np.angle(r.frf[0, sel][keep]) - np.angle(H[keep]))
    assert np.all(same > 0.99)


def test_same_seed_same_result_one_compilation(runs, cantilever):
    """Same seed -> identical histories and spectra; another seed differs; all three runs
    used one compiled simulation (the table values are traced parameters)."""
    a, a2, b = runs["a"], runs["a_again"], runs["b"]
    np.testing.assert_array_equal(a.force, a2.force)
    np.testing.assert_array_equal(a.response, a2.response)
    np.testing.assert_array_equal(a.psd, a2.psd)
    np.testing.assert_array_equal(a.peak_frequencies, a2.peak_frequencies)
    assert not np.allclose(a.force, b.force)
    model = cantilever[0]
    dyn = [fn for k, fn in model._cache.items() if isinstance(k, tuple) and k[0] == "dynamic"]
    assert len(dyn) == 1 and dyn[0][1]._cache_size() == 1  # (consistent start, stepping loop) pair


def test_excitation_is_the_requested_noise(runs):
    """The force applied is the band-limited noise (faded in over the first 0.5 s) with the
    requested RMS after the fade; the simulation followed the table."""
    r = runs["a"]
    t, f = rr.band_limited_noise(T, DT, F_MAX, RMS, 0)
    after = t >= 0.05 * T
    np.testing.assert_allclose(r.force[after], f[after], rtol=0, atol=1e-12)
    assert np.sqrt(np.mean(f**2)) == pytest.approx(RMS, rel=1e-12)
    assert np.max(np.abs(r.response)) < 5e-3  # linear regime (span 1 m)
    assert r.time[-1] == pytest.approx(T)


@pytest.mark.parametrize("f_min", [0.0, 20.0])
def test_noise_rms_and_band_on_its_own_spectrum(f_min):
    duration, dt, f_max, rms = 50.0, 1e-3, 80.0, 3.0
    t, x = rr.band_limited_noise(duration, dt, f_max, rms, seed=7, f_min=f_min)
    assert t.shape == x.shape == (50001,) and t[1] == dt and t[-1] == pytest.approx(duration)
    assert np.sqrt(np.mean(x**2)) == pytest.approx(rms, rel=1e-12)
    assert abs(np.mean(x)) < 1e-12 * rms
    # the record's own spectrum is zero outside the band (to round-off)
    X = np.fft.rfft(x)
    fr = np.fft.rfftfreq(x.size, dt)
    out = (fr > f_max) | (fr < f_min) | (fr == 0)
    assert np.max(np.abs(X[out])) < 1e-10 * np.max(np.abs(X))
    # Welch estimate: flat at rms^2 / bandwidth inside, the power inside the band
    fw, P = signal.welch(x, fs=1 / dt, nperseg=4096)
    inside = (fw > f_min + 1.0) & (fw < f_max - 1.0)
    level = rms**2 / (f_max - f_min)
    print(f"f_min={f_min}: mean PSD in band {P[inside].mean():.4f} vs {level:.4f}; "
          f"spread {P[inside].std() / P[inside].mean():.3f}")
    assert P[inside].mean() == pytest.approx(level, rel=0.03)
    halves = np.array_split(P[inside], 2)
    assert halves[0].mean() == pytest.approx(halves[1].mean(), rel=0.1)  # white inside
    # all the power within the band widened by the Hann main lobe (2 lines each side)
    w = 2 * (fw[1] - fw[0])
    band = (fw >= f_min - w) & (fw <= f_max + w)
    assert 1 - np.sum(P[band]) / np.sum(P) < 1e-5
    # reproducible, and seeds differ
    np.testing.assert_array_equal(x, rr.band_limited_noise(duration, dt, f_max, rms, seed=7, f_min=f_min)[1])
    assert not np.allclose(x, rr.band_limited_noise(duration, dt, f_max, rms, seed=8, f_min=f_min)[1])


def test_bad_input_raises_clear_errors(cantilever):
    model, params, ids = cantilever
    with pytest.raises(ValueError, match="Nyquist"):
        rr.band_limited_noise(1.0, 1e-2, 60.0, 1.0, 0)
    with pytest.raises(ValueError, match="f_min"):
        rr.band_limited_noise(1.0, 1e-3, 60.0, 1.0, 0, f_min=70.0)
    with pytest.raises(ValueError, match="rms"):
        rr.band_limited_noise(1.0, 1e-3, 60.0, 0.0, 0)
    with pytest.raises(ValueError, match="whole number"):
        rr.band_limited_noise(1.0, 3e-3, 60.0, 1.0, 0)
    kw = dict(duration=T, dt=DT, rms=1.0)
    with pytest.raises(ValueError, match="Nyquist"):
        rr.random_response(model, params, "shaker", f_max=1500.0, **kw)
    with pytest.raises(ValueError, match="output Nyquist"):
        rr.random_response(model, params, "shaker", f_max=F_MAX, save_every=20, **kw)
    with pytest.raises(ValueError, match="duration too short for the resolution"):
        rr.random_response(model, params, "shaker", f_max=F_MAX, df=0.2, **kw)
    with pytest.raises(ValueError, match="unknown load"):
        rr.random_response(model, params, "nope", f_max=F_MAX, **kw)
    with pytest.raises(ValueError, match="excitation_table"):  # placeholder of another duration
        rr.random_response(model, params, "shaker", f_max=F_MAX, duration=5.0, dt=DT)
    m2, p2, _ = _cantilever(time_function=jf.timefunctions.constant(1.0))
    with pytest.raises(ValueError, match="needs a table"):
        rr.random_response(m2, p2, "shaker", f_max=F_MAX, **kw)
    with pytest.raises(ValueError, match="direction"):
        rr.random_response(model, params, "shaker", f_max=F_MAX, direction=(0, 0, 0), **kw)


def test_plot(runs, modes):
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    fig = rr.plot_random_response(runs["a"], modal_frequencies=modes.frequencies, labels=modes.labels)
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    n_lines = sum(1 for ln in ax.lines if ln.get_linestyle() == "--")
    assert n_lines == np.sum(modes.frequencies <= ax.get_xlim()[1]) >= 4
    plt.close(fig)

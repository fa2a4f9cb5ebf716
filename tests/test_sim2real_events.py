"""Event detection, cell decomposition and the systematic gap of the sim-to-real diagnosis,
on signals whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest

from rough_terrain_env.sim2real import cells, events, gap


def test_baseline_scale_is_the_noise_sigma_and_ignores_a_trend():
    rng = np.random.default_rng(0)
    x = 0.098 * rng.standard_normal(4000) + np.linspace(0.0, 2.0, 4000)
    b = events.baseline(x, samples=4000)
    assert b.sigma == pytest.approx(0.098, rel=0.05)
    assert events.baseline(x[:100], samples=100).level == pytest.approx(np.median(x[:100]))
    with pytest.raises(ValueError, match="samples"):
        events.baseline(x, samples=4)


def test_onset_interpolates_the_crossing_of_a_ramp():
    t = np.arange(0.0, 1.0, 0.005)
    x = np.where(t > 0.4, 50.0 * (t - 0.4), 0.0)
    got = events.onset(t, x, level=0.0, threshold=0.6)
    assert got == pytest.approx(0.4 + 0.6 / 50.0, abs=1e-12)
    assert events.onset(t, x, level=0.0, threshold=0.6, start=0.7) == pytest.approx(0.7)
    assert events.onset(t, x, level=0.0, threshold=100.0) is None


def test_onset_of_a_noisy_step_is_within_a_sample():
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 2.0, 0.005)
    hits = []
    for _ in range(50):
        t0 = rng.uniform(0.8, 1.2)
        x = 9.81 + 0.1 * rng.standard_normal(t.size) + np.where(t >= t0, 8.0, 0.0)
        b = events.baseline(x, samples=100)
        got = events.onset(t, x, level=b.level, threshold=6 * b.sigma)
        assert got is not None
        hits.append(got - t0)
    assert max(abs(h) for h in hits) < 0.005


def test_local_lag_recovers_a_sub_sample_shift_with_its_sign():
    dt = 0.005
    t = np.arange(0.0, 1.0, dt)
    pulse = lambda c: np.exp(-(((t - c) / 0.02) ** 2))  # noqa: E731
    assert events.local_lag(pulse(0.5), pulse(0.5033), dt, max_lag=0.05) == pytest.approx(
        0.0033, abs=4e-4)
    assert events.local_lag(pulse(0.5), pulse(0.48), dt, max_lag=0.05) == pytest.approx(
        -0.02, abs=4e-4)
    with pytest.raises(ValueError, match="max_lag"):
        events.local_lag(pulse(0.5), pulse(0.5), dt, max_lag=0.001)


def test_band_components_partition_the_signal():
    rng = np.random.default_rng(2)
    dt = 0.005
    x = rng.standard_normal((3, 300))
    comps = cells.band_components(x, dt)
    np.testing.assert_allclose(comps.sum(axis=0), x, atol=1e-12)
    energy = (comps ** 2).sum(axis=-1)
    np.testing.assert_allclose(energy.sum(axis=0), (x ** 2).sum(axis=-1), rtol=1e-10)
    t = np.arange(300) * dt
    sine = np.sin(2 * np.pi * 10.0 * t)[None, :]
    e = (cells.band_components(sine, dt) ** 2).sum(axis=-1)[:, 0]
    assert e[1] / e.sum() > 0.99


def test_cells_locate_a_burst_in_its_phase_and_band():
    dt = 0.005
    tau = np.arange(-0.3, 1.2, dt)
    phases = cells.traverse_phases({"front_contact": 0.0, "front_leave": 0.04,
                                    "rear_contact": 0.09, "rear_leave": 0.13,
                                    "landing": 0.16}, tau[0], tau[-1] + dt)
    assert [p.name for p in phases] == list(cells.TRAVERSE_PHASES)
    burst = np.where((tau >= 0.5) & (tau < 0.9), np.sin(2 * np.pi * 45.0 * tau), 0.0)
    resid = np.vstack([np.zeros_like(tau), burst])
    e = cells.cell_energies(resid, tau, phases, dt)
    assert e.shape == (2, len(phases), len(cells.BANDS_HZ))
    c, p, b = np.unravel_index(np.argmax(e), e.shape)
    assert (c, phases[p].name, cells.band_label(cells.BANDS_HZ[b], dt)) == (
        1, "run_out", [30.0, 60.0])
    assert e[1, p, b] / e.sum() > 0.9


def test_a_perfect_model_has_zero_gap_and_an_offset_its_known_gap():
    from rough_terrain_env.sim2real import gap

    rng = np.random.default_rng(3)
    dt = 0.005
    sigma = 0.2
    trials = []
    for _ in range(10):
        shift = rng.uniform(0.0, dt)  # each trial samples at its own instants
        tau = np.arange(-0.3, 1.0, dt) + shift
        clean = np.vstack([np.sin(2 * np.pi * 3.0 * tau), np.exp(-((tau - 0.2) / 0.05) ** 2)])
        trials.append((tau, clean, clean + sigma * rng.standard_normal(clean.shape)))
    rep = gap.repeatability([t for t, _, _ in trials], [x for _, _, x in trials],
                            noise_variance=np.full(2, 1e-6))
    assert rep.source == "repeats" and rep.pairs == 45
    np.testing.assert_allclose(rep.variance, sigma ** 2, rtol=0.1)
    perfect = np.array([gap.normalised_gap(x, c, rep.variance) for _, c, x in trials])
    assert abs(perfect.mean()) < 0.1
    offset = np.array([gap.normalised_gap(x, c + 0.4, rep.variance) for _, c, x in trials])
    assert offset.mean() == pytest.approx((0.4 / sigma) ** 2, rel=0.15)
    single = gap.repeatability([trials[0][0]], [trials[0][2]], noise_variance=np.full(2, 0.01))
    assert single.source == "sensor_noise" and single.variance.tolist() == [0.01, 0.01]


def test_bootstrap_interval_covers_the_mean_and_is_deterministic():
    from rough_terrain_env.sim2real import gap

    v = np.random.default_rng(4).normal(1.0, 0.5, 200)
    m, lo, hi = gap.bootstrap_mean(v, seed=1)
    assert lo < m < hi and hi - lo == pytest.approx(2 * 1.96 * 0.5 / np.sqrt(200), rel=0.2)
    assert gap.bootstrap_mean(v, seed=1) == (m, lo, hi)


def test_systematic_gap_measures_a_common_departure_whatever_the_scatter() -> None:
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 400)
    scatter = rng.normal(size=(6, 3, t.size))
    common = np.sin(2 * np.pi * 3 * t)[None, None, :] * np.ones((6, 3, 1))
    assert gap.shared_energy(common) == pytest.approx(np.mean(common[0] ** 2))  # about 0.5 each
    assert abs(gap.shared_energy(scatter).mean()) < 0.02
    # Unbiased: nine times the scatter's energy moves the estimate, not its mean.
    for k in (1.0, 3.0):
        s = gap.systematic_gap({"a": common + k * scatter, "b": common - k * scatter[::-1]})
        assert s.interval[0] < 0.5 < s.interval[1]
        assert s.value == pytest.approx(0.5, abs=0.05 * k)
    null = gap.systematic_gap({"a": scatter, "b": 3.0 * scatter[::-1]})
    assert null.interval[0] < 0.0 < null.interval[1]
    # A set of one trial says nothing about what the repeats share.
    single = gap.systematic_gap({"a": common + scatter, "lone": 5.0 + scatter[:1]})
    assert set(single.per_set) == {"a"}
    with pytest.raises(ValueError, match="n >= 2 trials"):
        gap.shared_energy(scatter[:1])
    with pytest.raises(ValueError, match="no set with two or more trials"):
        gap.systematic_gap({"lone": scatter[:1]})

"""The particle-filter step of the C core (src/pf.c) against the float reference (same draws).

pf.c computes the particles as linear maps of the draws (f = e_v + G·g), e from the small
difference Δ = q⁻ − σ·q̃ with 16-bit products, the posterior from the weighted mean draw
ḡ = Γ/W and, for |v| < 2^−10, the small-angle form q⁻ + q⁻ ⊗ (0, v) − q⁻·|v|²/2; the general
case (large spreads) goes through the Q30 product and normalisation. These tests drive one
step through the binding (t_pf_update) on random inputs and bound the difference to float64.
"""
import math

import numpy as np
import pytest
from hypothesis import given, settings as hsettings, strategies as st

from dipahrs.compare import angle_deg
from dipahrs.reference import Settings

fw = pytest.importorskip("dipahrs.firmware")
FFI, LIB = fw.load()
DT_US = 3500


def _step(s, err, shrink, seed, same=False):
    """One C step and one float step on the same (rounded) inputs; returns (qc, qf, qp)."""
    from dipahrs import quat as Q
    from dipahrs.reference.pf import particle_update
    from dipahrs.reference.state import make_config, make_state
    rng = np.random.default_rng(seed)
    qp = Q.normalize(rng.standard_normal(4))
    ax = rng.standard_normal(3)
    qm = qp.copy() if same else Q.mul(qp, Q.from_rotvec(ax / np.linalg.norm(ax) * err))
    if rng.random() < 0.5:
        qm = -qm                          # the other hemisphere: σ = −1 in pf.c
    qpi = [int(round(v * 2 ** 30)) for v in qp]
    qmi = [int(round(v * 2 ** 30)) for v in qm]
    core = fw.Core(s)
    out = FFI.new("int32_t[4]")
    LIB.t_pf_update(core._st, qpi, qmi, int(round(shrink * 2 ** 30)), DT_US, out)
    qc = np.array(list(out)) / 2 ** 30
    qf = particle_update(make_config(s)[()], make_state(s)[()], np.array(qpi) / 2 ** 30,
                         np.array(qmi) / 2 ** 30, DT_US * 1e-6, shrink)
    return qc, qf, np.array(qpi) / 2 ** 30


def _angle(a, b):
    return math.radians(angle_deg(a[None], b[None])[0])


@hsettings(max_examples=60)
@given(err=st.floats(1e-7, 0.8), aniso=st.booleans(), shrink=st.sampled_from([1.0, 0.5, 0.1]),
       particles=st.sampled_from([8, 16, 32]), seed=st.integers(0, 2 ** 32 - 1))
def test_step_matches_float_for_every_particle_count(err, aniso, shrink, particles, seed):
    """Bound (docs/FIXED_POINT.md, engineer A block): 3e-4 of the per-sample spread plus 3e-5
    of the error angle — the 16-bit particles, the Q6 mean draw and the 16-bit 1/W
    (relative 1.6e-4 of the correction, which is <= ~3.5 spreads). From 8 particles: with one
    or two, the mean *is* a draw, and its mantissa has the block exponent's resolution
    (~|e|/2^15 when the error dominates: up to 3e-5·|e|, not averaged)."""
    s = Settings(anisotropic=aniso, particles=particles)
    qc, qf, _ = _step(s, err, shrink, seed)
    spread = s.sigma_heading_rad_s * DT_US * 1e-6
    assert _angle(qc, qf) < 3e-4 * spread + 3e-5 * err + 1e-8


@hsettings(max_examples=40)
@given(err=st.floats(1e-7, 0.8), aniso=st.booleans(), seed=st.integers(0, 2 ** 32 - 1))
def test_small_angle_posterior_stays_unit(err, aniso, seed):
    """q⁺ = q⁻ + q⁻⊗(0, v) − q⁻·(|v|²/2 + δq·c): |q⁺| = 1 within a few Q30 LSB (4e-9)."""
    qc, _, _ = _step(Settings(anisotropic=aniso), err, 1.0, seed)
    assert abs(np.linalg.norm(qc) - 1.0) < 4e-9


@hsettings(max_examples=20)
@given(sigma=st.floats(6.0, 10.0), aniso=st.booleans(), seed=st.integers(0, 2 ** 32 - 1))
def test_large_spread_takes_the_general_posterior(sigma, aniso, seed):
    """σ·dt of 0.02–0.035 rad: the mean correction exceeds 2^−10 and pf.c takes the Q30
    product + normalisation; the result still follows float within 0.5 % of the spread."""
    s = Settings(anisotropic=aniso, sigma_tilt_rad_s=sigma, sigma_heading_rad_s=sigma)
    qc, qf, qp = _step(s, 0.05, 1.0, seed)
    spread = sigma * DT_US * 1e-6
    assert _angle(qp, qf) > 2 ** -8           # |v|∞ > 2^−10: the general case ran
    assert _angle(qc, qf) < 5e-3 * spread
    assert abs(np.linalg.norm(qc) - 1.0) < 4e-9


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_paper_mode_exact_hit_gives_finite_unit_posterior(seed):
    """ε₁ = 0 (lik_eps_rel = 0) and q̃ = q⁻: a draw can make c = 0 exactly only in theory, but
    the L = ∞ bookkeeping (exponent 16383) and tiny factors must keep the result finite and
    close to float."""
    s = Settings(lik_eps_rel=0.0)
    qc, qf, _ = _step(s, 0.0, 1.0, seed, same=True)
    spread = s.sigma_heading_rad_s * DT_US * 1e-6
    assert np.all(np.isfinite(qc))
    assert abs(np.linalg.norm(qc) - 1.0) < 4e-9
    assert _angle(qc, qf) < 3e-3 * spread


def test_steps_are_deterministic_and_advance_the_lanes():
    """Same state + inputs → same bits; the next step draws new numbers (the lanes moved)."""
    s = Settings()
    core = fw.Core(s)
    qpi = [2 ** 30, 0, 0, 0]
    qmi = [1073741000, 30000, -20000, 10000]
    outs = []
    for _ in range(2):
        out = FFI.new("int32_t[4]")
        LIB.t_pf_update(core._st, qpi, qmi, 2 ** 30, DT_US, out)
        outs.append(list(out))
    core2 = fw.Core(s)
    out = FFI.new("int32_t[4]")
    LIB.t_pf_update(core2._st, qpi, qmi, 2 ** 30, DT_US, out)
    assert list(out) == outs[0]
    assert outs[0] != outs[1]

"""Coverage of the 95 % intervals ``matrix ± 1.96 std`` by Monte Carlo (issue 22, item 4).

Every entry of the upper triangle of ``C`` is one interval; the seeds are independent,
the entries of one seed are not (one fit), so the binomial standard error of a
coverage is taken over the seeds, ``se = √(p (1 - p) / n_seeds)``: conservative (the
entries add information), and a coverage is asserted within three of them of its
nominal 95 %. ``benchmarks/bench_coverage.py`` runs the same study with more seeds
(``benchmarks/results/coverage.md``).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import scipy.linalg as sla

import specbasis as sb
from specbasis.examples import beam_translations, clamped_beam, random_system

NOMINAL = 0.95


def tolerance(n_seeds: int) -> float:
    return 3 * math.sqrt(NOMINAL * (1 - NOMINAL) / n_seeds)


def coverage(results, truths, attr: str) -> float:
    hits = []
    for r, truth in zip(results, truths, strict=True):
        iu = np.triu_indices(truth.shape[0])
        hits.append(np.abs(r.matrix - truth)[iu] <= 1.96 * getattr(r, attr)[iu])
    return float(np.mean(hits))


def identify(data, M, K):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return sb.identify_damping(data, M, K, full_output=True)


def test_fisher_intervals_cover_at_their_nominal_rate_without_model_error():
    n = 60
    results, truths = [], []
    for seed in range(n):
        system = random_system(3, rng=seed, band=(1.0, 4.0), damping_ratio=0.02)
        wn = system.natural_frequencies()
        w = np.linspace(0.7 * wn[0], 1.2 * wn[-1], 150)
        X = sb.add_noise(system.frf(w), 0.02, rng=[3, seed])
        results.append(identify(sb.ResponseData.from_frf(X, w), system.M, system.K))
        truths.append(system.C)
    # The model is right: the verdict is consistent and the Fisher information kept.
    assert all(r.std_method == "fisher" and r.verdict == "consistent" for r in results)
    c = coverage(results, truths, "std")
    assert NOMINAL - tolerance(n) <= c <= 0.995, c
    assert all(r.undetermined == () for r in results)


def beam(dashpot: float):
    """A damped cantilever, SEREP-condensed to 4 translations; the projected damping."""
    b = clamped_beam(40)
    tr = beam_translations(40)
    C = 2e-3 * b.K + 0.5 * b.M
    C[tr[20], tr[20]] += dashpot  # a local dashpot: the damping is not proportional
    full = sb.System(b.M, b.K, C=C)
    r = tr[[9, 19, 29, 39]]
    wn = full.natural_frequencies()
    w = np.linspace(0.5 * wn[0], 1.1 * wn[3], 400)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reduced = sb.condense(b.M, b.K, r, w, method="serep")
    _, psi = sla.eigh(b.K, b.M, subset_by_index=[0, 3])
    T = psi @ np.linalg.inv(psi[r])
    projected = (T.T @ C @ T + (T.T @ C @ T).T) / 2
    return full.frf(w, coordinates=r), w, reduced, projected


def model_error_study(dashpot: float, level: float, n: int):
    H, w, reduced, projected = beam(dashpot)
    results = [identify(sb.ResponseData.from_frf(sb.add_noise(H, level, rng=[7, s]), w),
                        reduced.M, reduced.K) for s in range(n)]
    return results, [projected] * n


def test_default_intervals_cover_the_projected_truth_under_model_error():
    n = 30
    results, truths = model_error_study(0.2, 0.01, n)
    assert all(r.verdict == "model-error" for r in results)
    assert all(r.std_method in ("sandwich", "block-sandwich") for r in results)
    c, c_fisher = coverage(results, truths, "std"), coverage(results, truths, "std_fisher")
    # Measured with 100 seeds (coverage.md): 0.950 against Fisher's 0.574 (the least-squares
    # fit in receptance under model error is not the noise model's maximum likelihood).
    assert c >= NOMINAL - tolerance(n), c
    assert c_fisher <= 0.8 < c, (c_fisher, c)


@pytest.mark.slow
@pytest.mark.parametrize("dashpot, level", [(0.2, 0.03), (3.0, 0.01), (3.0, 0.03)])
def test_default_intervals_beat_fisher_at_larger_model_error(dashpot, level):
    n = 60
    results, truths = model_error_study(dashpot, level, n)
    c, c_fisher = coverage(results, truths, "std"), coverage(results, truths, "std_fisher")
    # The larger dashpot makes a bias common to every line (θ* 1.8 % from the projected
    # truth), which no spread over the lines holds: the default covers less than 95 %
    # there (coverage.md), still far more than Fisher.
    assert c >= 0.8 and c > c_fisher + 0.1, (c, c_fisher)

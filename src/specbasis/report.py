"""Written outputs: results as JSON and a Markdown report of the paper's example."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ._atomic import write_text

__all__ = ["jsonable", "paper_example_markdown", "write_json", "write_paper_example"]


def jsonable(obj):
    """``obj`` with NumPy values, tuples and paths made JSON types.

    Complex numbers become ``{"real": x, "imag": y}``; NaN and infinities
    ``None`` (JSON has neither).
    """
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    if isinstance(obj, complex):
        return {"real": jsonable(obj.real), "imag": jsonable(obj.imag)}
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_json(path, obj) -> Path:
    """Write ``obj`` (dicts, lists, numbers, NumPy values) as indented JSON, atomically."""
    return write_text(path, json.dumps(jsonable(obj), indent=2) + "\n")


def _fmt(values, digits=3):
    return ", ".join(f"{v:.{digits}g}" for v in values)


def paper_example_markdown(results: dict, figures=("fig2_mobilities.png", "fig3_basis.png")) -> str:
    """The paper's statements beside what was computed, as Markdown."""
    r = results
    ident = r["identification"]
    pb, fb = ident["paper_band"], ident["all_resonances_band"]
    dyn = r["dynamical_basis_functions"]
    lines = [
        "# Fabunmi (1988), numerical example — reproduced by specbasis",
        "",
        f"Three lumped masses on hysteretically damped springs; {r['n_frequency_lines']} lines "
        f"in {r['band_rad_s'][0]}–{r['band_rad_s'][1]} rad/s; measurement errors up to "
        f"{100 * r['noise_level']:.0f} % (noise seed {r['seed']}).",
        "",
        "| The paper says | specbasis computed |",
        "|---|---|",
        "| \"this frequency range includes only two of the system resonances\" "
        f"| natural frequencies {_fmt(r['natural_frequencies_rad_s'], 4)} rad/s: "
        f"**{r['resonances_in_band']}** in the band |",
        "| Fig. 3: \"only the first two [basis arrays] exhibit the dynamical characteristics\" "
        f"| dynamical basis functions: **{', '.join(map(str, dyn))}**; Gram–Schmidt residuals "
        f"{_fmt(r['basis_residuals'])} against the threshold {r['rank_threshold']:.3g} "
        f"(3 × estimated noise {r['noise_estimated']:.3g}; true rms {r['noise_true_rms']:.3g}) |",
        "| \"the maximum dynamical rank of the forced response matrix will be two\" "
        f"| dynamical rank **{r['dynamic_rank']}** (noise estimated), "
        f"{r['dynamic_rank_given_noise']} (noise level given) |",
        "| \"the numerical rank ... may be as high as the number of measurement locations\" "
        f"| numerical rank **{r['numerical_rank']}** of the 6 × {r['n_frequency_lines']} matrix |",
        "| the pseudoinverse X⁺ = φ^H A⁻¹ \"satisfies all four Moore–Penrose conditions\" "
        f"| relative residuals of Eqs. (10)–(13): {_fmt(r['moore_penrose_errors'], 2)} |",
        "| \"A three-degree-of-freedom model ... may not be unique to the structure\" "
        f"| K + iD of the 3-DOF model by Eq. (22) over {pb['band_rad_s'][0]}–"
        f"{pb['band_rad_s'][1]} rad/s: dynamical rank {pb['dynamic_rank']} < R = "
        f"{pb['model_order_R']}, NonUniqueWarning "
        f"{'issued' if pb['non_unique_warning'] else 'not issued'}; errors "
        f"{100 * pb['stiffness_relative_error']:.0f} % (K), "
        f"{100 * pb['damping_relative_error']:.0f} % (D) |",
        "",
        "## Beyond the paper's text",
        "",
        f"- Noise-free, the same six mobilities have dynamical rank "
        f"{r['dynamic_rank_noise_free']}: the third mode (6.41 rad/s, above the band) leaves a "
        f"residual of {r['basis_residuals_noise_free'][2]:.2g} in basis function 3, far below "
        f"the noise, which is why the paper sees only two dynamical functions.",
        f"- Over {fb['band_rad_s'][0]}–{fb['band_rad_s'][1]} rad/s, where all three resonances "
        f"lie, Eq. (22) gives errors of {100 * fb['stiffness_relative_error']:.0f} % (K) and "
        f"{100 * fb['damping_relative_error']:.0f} % (D) at this noise (dynamical rank "
        f"{fb['dynamic_rank']}"
        f"{', still warned' if fb['non_unique_warning'] else ''}): the third mode's share of "
        "the response norm is small next to 5 % multiplicative noise at the first two peaks, "
        "and the paper's least-squares estimator is biased by noise in X.",
        "",
        "## Assumptions",
        "",
        "- Fig. 1 is not in the text: the chain ground–k1–m1–k2–m2–k3–m3 with m = (1, 0.5, 0.5), "
        "k + id = (1 + 0.05i, 1 + 0.05i, 10 + 0.5i), which puts exactly two resonances in the "
        "band.",
        "- The paper prints the noise factor as (1 + e_r) + i(1 + e_i), which would multiply every "
        "value by (1 + i); its stated intent, errors of up to 5 % of each value, is "
        "(1 + e_r) + i e_i with e_r, e_i uniform in [−0.05, 0.05] (rms 4.1 %).",
        "- \"Displacement mobilities\" are receptances (displacement per unit force).",
        "- A basis function is called dynamical when its Gram–Schmidt residual exceeds three "
        "times the relative noise level (`specbasis.spectral_basis`), the quantitative form "
        "of the visual judgement of Fig. 3.",
        "",
    ]
    for fig in figures:
        lines += [f"![{fig}]({fig})", ""]
    return "\n".join(lines)


def write_paper_example(example, out) -> dict:
    """Write ``fig2_mobilities.png``, ``fig3_basis.png``, ``results.json``, ``report.md``.

    Parameters
    ----------
    example : PaperExample
        From :func:`specbasis.paper_example.run_paper_example`.
    out : path-like
        Output folder (created if missing).

    Returns
    -------
    dict
        The results written to ``results.json``, plus ``"files"``: the paths.
    """
    from .plots import plot_basis, plot_frfs, save_figure

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = example.summary()
    wn = example.natural_frequencies
    fig2 = plot_frfs(
        example.omega,
        example.Y,
        example.labels,
        wn,
        title=f"Fig. 2: displacement mobilities with {100 * example.noise_level:.0f} % "
        "random error",
    )
    fig3 = plot_basis(example.omega, example.basis, example.labels, wn)
    files = {
        "fig2": save_figure(fig2, out / "fig2_mobilities.png"),
        "fig3": save_figure(fig3, out / "fig3_basis.png"),
        "results": write_json(out / "results.json", results),
        "report": write_text(out / "report.md", paper_example_markdown(results)),
    }
    results["files"] = {k: str(v) for k, v in files.items()}
    return results

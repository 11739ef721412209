"""
The paper's numerical example: ``specbasis demo``
=================================================

Fabunmi's three-mass example through ``specbasis demo``: the paper's Figs. 2 and 3 and
the dynamical rank 2 of six noisy mobilities.

What it demonstrates
--------------------
Fabunmi's (1988) three-mass example end to end, with the one command a newcomer runs
first: the six mobilities of the chain with up to 5 % noise (the paper's Fig. 2), their
spectral basis ``X = A φ`` (Fig. 3) and the verdict: numerical rank 6 but **dynamical
rank 2** — only two basis functions carry the structure's dynamics in 0.1–3.0 rad/s,
where exactly two modes resonate (Eq. 19), so a 3-DOF model identified from this band
is not unique.

The system (Fig. 1 is missing from the paper's text; see the theory page): the chain
ground–k1–m1–k2–m2–k3–m3, m = (1, 0.5, 0.5), k + id = (1 + 0.05i, 1 + 0.05i, 10 + 0.5i),
natural frequencies 0.616, 1.603 and 6.407 rad/s.

Equivalent shell command::

    specbasis demo --out OUT

Writes into ``--out``: ``fig2_mobilities.png``, ``fig3_basis.png``, ``results.json`` and
``report.md`` (the paper's statements beside what was computed).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

# The shared helper that runs the command line lives beside this script. (The docs'
# gallery runs the scripts from this folder, without __file__.)
HERE = Path(globals().get("__file__", "_")).resolve().parent
sys.path.insert(0, str(HERE))
from _cli import command_folder, relative, run  # noqa: E402

DESCRIPTION = "The paper's numerical example: specbasis demo"


def main(argv=None) -> dict:
    """Run ``specbasis demo``; return its results (``results.json``)."""
    parser = argparse.ArgumentParser(description=DESCRIPTION)
    parser.add_argument("--out", type=Path, default=Path("paper-example-output"),
                        help="output folder (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="noise seed (default: %(default)s)")
    args = parser.parse_args(argv)
    here = command_folder(args.out)  # where the command runs: it names OUT from there
    r = run(["demo", "--out", relative(args.out, here), "--seed", args.seed, "--json",
             "--quiet"], cwd=here)
    print(f"dynamical rank {r['dynamic_rank']} (paper: 2), numerical rank "
          f"{r['numerical_rank']}")
    print("basis residuals:", ", ".join(f"{v:.3g}" for v in r["basis_residuals"]))
    print(f"rank threshold {r['rank_threshold']:.3g} from the estimated noise level "
          f"{r['noise_estimated']:.3g}")
    return r


if __name__ == "__main__":
    main()

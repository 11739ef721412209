"""sphinx-gallery hooks: where each example writes, and the figures it wrote.

The worked examples drive the command line, which saves its figures as files rather
than leaving them open in matplotlib; ``written_figures`` embeds the PNG files an
example wrote into its ``--out`` folder, in the order of their names.
"""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

from sphinx_gallery.scrapers import figure_rst

OUTPUT = Path(__file__).resolve().parents[1] / "_build" / "gallery-output"


def _out(src_file) -> Path:
    return OUTPUT / Path(src_file).stem


def reset_argv(gallery_conf, script_vars) -> list[str]:
    """The command-line arguments of an example: an output folder under docs/_build.

    Also, just before it runs, other libraries' deprecation notices to their callers are
    silenced (pyparsing 3.3 under matplotlib 3.8 drawing mathtext): they are not the
    example's output, and printed the build machine's site-packages paths into its page.
    """
    warnings.filterwarnings("ignore", category=DeprecationWarning,
                            module=r"(matplotlib|pyparsing)(\.|$)")
    out = _out(script_vars["src_file"])
    shutil.rmtree(out, ignore_errors=True)
    return ["--out", str(out)]


def written_figures(block, block_vars, gallery_conf) -> str:
    """reST for the PNG files the example wrote (not yet shown), copied into the gallery."""
    out = _out(block_vars["src_file"])
    seen = block_vars.setdefault("_specbasis_seen", set())
    pngs = sorted(p for p in out.rglob("*.png") if p not in seen) if out.is_dir() else []
    images = []
    for png, target in zip(pngs, block_vars["image_path_iterator"], strict=False):
        shutil.copyfile(png, target)
        seen.add(png)
        images.append(target)
    return figure_rst(images, gallery_conf["src_dir"])


#: The gallery's order: the paper first, then the data's path from simulated to real tests.
ORDER = ("paper_example.py", "simulated_beam_test.py", "measured_beam_bands.py",
         "hammer_test.py", "shaker_test.py", "plate_test.py", "condensation_study.py")


class ExampleOrder:
    """sphinx-gallery ``within_subsection_order``: :data:`ORDER`, others after by name."""

    def __init__(self, src_dir):
        self.src_dir = src_dir

    def __call__(self, filename: str):
        name = Path(filename).name
        return (ORDER.index(name) if name in ORDER else len(ORDER), name)

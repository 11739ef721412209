"""The pinned environment of ``make test`` and its two neighbours (``python .ci/pins.py --help``).

``constraints.txt`` pins every package ``make`` installs, tools and runtime dependencies
alike, to the exact versions a green run used, so that a release on the index cannot break
a fresh clone. Three commands keep it honest:

- ``lock``: write ``constraints.txt`` from the environment this interpreter runs in (a
  fresh venv with ``pip install -e '.[test,docs]'`` and no constraints: ``make lock``);
- ``drift``: list the packages of this environment whose version differs from the pins
  (``make test-latest`` prints it before running the suite on the newest releases);
- ``oldest``: print the constraints of ``make test-oldest``: the runtime dependencies at
  the lower bounds ``pyproject.toml`` states, everything else as pinned.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import tomllib
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CONSTRAINTS = ROOT / "constraints.txt"
PYPROJECT = ROOT / "pyproject.toml"

HEADER = """\
# Exact versions of every package `make` installs (tools, docs, tests and the runtime
# dependencies): pip reads this file for the venv and for the isolated build of the package
# (PIP_CONSTRAINT), so a fresh clone runs what CI ran. Written by `make lock`; do not edit
# by hand. `make test-latest` runs the suite on the newest releases and lists what differs;
# `make test-oldest` on the lower bounds of pyproject.toml.
"""


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def read_pins(path: Path = CONSTRAINTS) -> dict[str, tuple[str, str]]:
    """``{canonical name: (name as written, version)}`` of the ``name==version`` lines."""
    pins = {}
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        name, sep, version = line.partition("==")
        if not sep:
            raise SystemExit(f"{path}: {line!r} is not name==version")
        pins[_canonical(name)] = (name.strip(), version.strip())
    return pins


def installed() -> dict[str, tuple[str, str]]:
    out = {}
    for dist in metadata.distributions():
        name = dist.metadata["Name"]
        if name:
            out[_canonical(name)] = (name, dist.version)
    return out


def runtime_bounds() -> dict[str, str]:
    """``{canonical name: lower bound}`` of ``[project] dependencies``."""
    deps = tomllib.loads(PYPROJECT.read_text())["project"]["dependencies"]
    bounds = {}
    for spec in deps:
        match = re.fullmatch(r"\s*([A-Za-z0-9_.-]+)\s*>=\s*([0-9][^,;\s]*)\s*", spec)
        if not match:
            raise SystemExit(f"pyproject.toml: dependency {spec!r} has no plain lower bound")
        bounds[_canonical(match[1])] = match[2]
    return bounds


def lock(_args) -> int:
    """Write constraints.txt from this environment."""
    from packaging.requirements import Requirement

    config = tomllib.loads(PYPROJECT.read_text())
    project = _canonical(config["project"]["name"])
    pins = {k: v for k, v in installed().items() if k != project}
    # The build backend lives only in pip's isolated build environment: its pin is the
    # release installed here, which must be one the build accepts (make lock upgrades it).
    missing = [str(r) for r in map(Requirement, config["build-system"]["requires"])
               if _canonical(r.name) not in pins
               or not r.specifier.contains(pins[_canonical(r.name)][1])]
    if missing:
        raise SystemExit(f"lock: install the build requirements {missing} into this "
                         "environment first (make lock does)")
    lines = [HEADER] + [f"{name}=={version}" for _, (name, version) in sorted(pins.items())]
    tmp = CONSTRAINTS.with_suffix(".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    os.replace(tmp, CONSTRAINTS)
    print(f"wrote {CONSTRAINTS.relative_to(ROOT)}: {len(pins)} pins")
    return 0


def drift(_args) -> int:
    """List the installed packages whose version differs from constraints.txt."""
    pins, have = read_pins(), installed()
    rows = [(name, version, have[key][1]) for key, (name, version) in sorted(pins.items())
            if key in have and have[key][1] != version]
    new = [have[key] for key in sorted(set(have) - set(pins))
           if key != _canonical("specbasis")]
    if not rows and not new:
        print("drift: every installed package is at its pinned version")
        return 0
    width = max([len(r[0]) for r in rows] + [len(n) for n, _ in new] + [7])
    print(f"drift: {len(rows)} package(s) newer or older than constraints.txt"
          + (f", {len(new)} not pinned" if new else ""))
    print(f"  {'package':<{width}}  {'pinned':>12}  {'installed':>12}")
    for name, pinned, now in rows:
        print(f"  {name:<{width}}  {pinned:>12}  {now:>12}")
    for name, now in new:
        print(f"  {name:<{width}}  {'-':>12}  {now:>12}")
    return 0


def oldest(_args) -> int:
    """Print the constraints of make test-oldest."""
    bounds = runtime_bounds()
    pins = read_pins()
    print("# make test-oldest: the runtime dependencies at their lower bounds; the rest pinned")
    for key, version in sorted(bounds.items()):
        print(f"{pins.get(key, (key, ''))[0]}=={version}")
    for key, (name, version) in sorted(pins.items()):
        if key not in bounds and key not in OLDEST_FREE:
            print(f"{name}=={version}")
    return 0


#: Packages left to the resolver in ``make test-oldest``: they follow the runtime
#: dependencies (their pinned releases need a newer numpy or matplotlib than the bounds).
OLDEST_FREE: set[str] = set()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for fn in (lock, drift, oldest):
        sub.add_parser(fn.__name__, help=(fn.__doc__ or "").strip() or None).set_defaults(fn=fn)
    args = parser.parse_args(argv)
    return args.fn(args)


if __name__ == "__main__":
    sys.exit(main())

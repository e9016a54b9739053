"""`cranksynth reproduce`: the scripts of studies/ that reproduce the dissertation."""

from __future__ import annotations

import argparse
import sys

from cranksynth._util import outdir
from cranksynth.errors import ParameterError

#: The command's name, its help line and the examples of its --help.
NAME = "reproduce"
HELP = "run the scripts in studies/ that reproduce the dissertation's figures and tables"
EXAMPLES = ["cranksynth reproduce --list", "cranksynth reproduce table_6_2 --out /tmp/studies",
            "cranksynth reproduce all"]


def studies_dir():
    """The studies/ directory of the source tree (the package's parent)."""
    from pathlib import Path

    return Path(__file__).resolve().parents[2] / "studies"


def available_studies() -> dict:
    """name -> (path, first docstring line) of the scripts in studies/."""
    import ast

    root = studies_dir()
    out = {}
    if not root.is_dir():
        return out
    for f in sorted(root.glob("*.py")):
        if f.name.startswith("_"):
            continue
        try:
            doc = ast.get_docstring(ast.parse(f.read_text(encoding="utf-8"))) or ""
        except (SyntaxError, UnicodeDecodeError):
            doc = ""
        out[f.stem] = (f, doc.strip().splitlines()[0] if doc.strip() else "")
    return out


def run(args: argparse.Namespace) -> int:
    import subprocess
    import time

    studies = available_studies()
    if not studies:
        raise ParameterError("studies", str(studies_dir()),
                             "a directory with study scripts (a source checkout)")
    if args.name is None or args.list:
        if args.list and args.name is not None:
            raise ParameterError("--list", True, "without a study name")
        print(f"studies in {studies_dir()} (run one with `cranksynth reproduce NAME`, all with `all`):")
        for name, (_, doc) in studies.items():
            print(f"  {name:<24} {doc}")
        return 0
    names = list(studies) if args.name == "all" else [args.name]
    for n in names:
        if n not in studies:
            raise ParameterError("name", n, "one of " + ", ".join(["all", *studies]))
    base = outdir.check_parent_dir(args.out, "--out") if args.out is not None else studies_dir() / "out"
    failed = []
    for n in names:
        out = base / n
        t0 = time.perf_counter()
        if not args.quiet:
            print(f"reproduce {n} -> {out}", flush=True)
        rc = subprocess.run([sys.executable, str(studies[n][0]), "--out", str(out)], check=False).returncode
        if not args.quiet:
            print(f"  {n}: {'ok' if rc == 0 else f'FAILED (exit {rc})'} in {time.perf_counter() - t0:.1f} s",
                  flush=True)
        if rc != 0:
            failed.append(f"{n} (exit {rc})")
    if failed:
        print(f"cranksynth: numerical failure: {len(failed)} of {len(names)} studies failed: "
              + ", ".join(failed), file=sys.stderr)
        return 1
    return 0


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", nargs="?", default=None,
                   help="a script of studies/ (without .py), or `all`; none: list them")
    p.add_argument("--list", action="store_true", help="list the studies and exit")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="parent of the output directories, one per study [studies/out]")
    p.add_argument("--quiet", action="store_true", help="no progress lines")

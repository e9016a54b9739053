"""Generate docs/api.md from the docstrings of cranksynth's public names.

Usage (from the repository root)::

    python docs/gen_api.py            # rewrite docs/api.md
    python docs/gen_api.py --check    # exit 1 if docs/api.md is out of date

The reference lists, module by module, every name in the module's
``__all__`` (or the listed names), with its signature and its docstring
verbatim (numpydoc sections are plain text).  Modules that are not
importable in this checkout are listed as such instead of failing.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: (module, names or None for __all__, what it is)
MODULES = [
    ("cranksynth", None, "The package: designs, orbits, branches, tongues, sweeps, optimization."),
    ("cranksynth.analysis.design", None, "Design optimization: problems, objective and constraint terms, optimizers."),
    ("cranksynth.core.lmi", None, "Quadratic Lyapunov (stability) certificates of sets of matrices."),
    ("cranksynth.analysis.certificates", ["BandCertificate", "RobustEstimate", "RobustCertificate",
                                          "band_certificate", "robust_certificate"],
     "The rod's certificates over a speed band and a box of design tolerances."),
    ("cranksynth.rod.mms", None, "Multiple-scales (chapter 4) predictions."),
    ("cranksynth.rod.stress", None, "Stresses of a periodic response, the Euler load, the validity bound."),
    ("cranksynth.plotting", ["plot_branch", "plot_orbit", "plot_trajectory", "plot_tongue", "tongue_polygon",
                             "design_label", "stability_segments", "branch_pieces"],
     "Figures in the dissertation's style."),
    ("cranksynth.study", None, "Studies: the specification, the runner, the numbers."),
    ("cranksynth.study.ranges", ["study_range", "StudyRange", "Resonance", "harmonics_range"],
     "The speed range of a study centred on its operating speed, and the resonances it covers."),
    ("cranksynth.study.verdict", ["unstable_bands", "fold_regions", "speeds_to_avoid", "margins",
                                  "hardware_flags", "verdict"],
     "Bands from located points, speeds to avoid, margins, hardware plausibility, the verdict."),
    ("cranksynth.study.commands", ["orbit_result", "response_result", "tongue_result", "branch_table"],
     "The computations behind the CLI's single commands."),
    ("cranksynth.study.slender", ["distributed_check", "slenderness_check", "axial_frequency"],
     "When the single-mode model is enough: the distributed rod against the simple one."),
    ("cranksynth.study.dissertation", ["dissertation_check", "printed_form", "left_out"],
     "The dissertation's printed equation (4.21) against the rod a study analyses."),
    ("cranksynth.report", None, "HTML reports with figures and data.json."),
    ("cranksynth.report.sections", ["SECTIONS", "register_section"], "The sections of a report page."),
    ("cranksynth.report.data", ["from_data", "ReportData", "Section", "Num", "Text", "Flag", "Raw"],
     "The typed data of a report page: one schema per section of data.json."),
    ("cranksynth.cli", ["main", "COMMANDS"], "The `cranksynth` command line."),
]


def _signature(obj) -> str:
    try:
        return str(inspect.signature(obj))
    except (TypeError, ValueError):
        return ""


def _doc(obj) -> str:
    d = inspect.getdoc(obj) or "(no docstring)"
    return d.replace("```", "'''")


def _entry(modname: str, name: str, obj) -> list[str]:
    if inspect.isclass(obj):
        head = f"### class `{name}{_signature(obj)}`"
    elif callable(obj):
        head = f"### `{name}{_signature(obj)}`"
    elif inspect.ismodule(obj):
        head = f"### module `{name}`"
    else:
        return [f"### `{name}`", "", f"A constant of `{modname}` ({type(obj).__name__}).", ""]
    out = [head, "", "```text", _doc(obj), "```", ""]
    if inspect.isclass(obj):
        for mname, m in inspect.getmembers(obj):
            if mname.startswith("_") or mname in getattr(obj, "__dataclass_fields__", {}):
                continue
            if not (inspect.isfunction(m) or isinstance(inspect.getattr_static(obj, mname), property)):
                continue
            if getattr(m, "__qualname__", "").split(".")[0] != obj.__name__ and not isinstance(
                    inspect.getattr_static(obj, mname), property):
                continue
            doc = inspect.getdoc(m)
            if not doc:
                continue
            sig = "" if isinstance(inspect.getattr_static(obj, mname), property) else _signature(m)
            out += [f"- `{name}.{mname}{sig}`: " + doc.strip().splitlines()[0]]
        if out[-1] != "":
            out.append("")
    return out


def generate() -> str:
    lines = ["# API reference", "",
             "Generated from the docstrings by `python docs/gen_api.py` (do not edit by hand; rerun it).",
             "Names are grouped by module; `import cranksynth as cs` gives the first group.", ""]
    toc, body = [], []
    for modname, names, what in MODULES:
        anchor = modname.replace(".", "")
        toc.append(f"- [`{modname}`](#{anchor}): {what}")
        body += [f"## {modname}", ""]
        try:
            mod = importlib.import_module(modname)
        except ImportError as exc:
            body += [f"Not available in this checkout ({exc}).", ""]
            continue
        if mod.__doc__:
            body += [inspect.cleandoc(mod.__doc__).split("\n\n")[0], ""]
        names = list(names or getattr(mod, "__all__", []))
        for name in names:
            if not hasattr(mod, name):
                body += [f"### `{name}`", "", "(listed but not defined in this checkout)", ""]
                continue
            body += _entry(modname, name, getattr(mod, name))
    return "\n".join(lines + toc + [""] + body).rstrip() + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if docs/api.md differs")
    ap.add_argument("--out", default=str(ROOT / "docs" / "api.md"))
    args = ap.parse_args(argv)
    text = generate()
    out = Path(args.out)
    if args.check:
        same = out.exists() and out.read_text(encoding="utf-8") == text
        print(f"{out}: {'up to date' if same else 'OUT OF DATE (run python docs/gen_api.py)'}")
        return 0 if same else 1
    from cranksynth import files

    files.write_text(out, text)
    print(f"wrote {out} ({len(text.splitlines())} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Write tests/golden/special_points.json: the behaviour to preserve.

Every located special point (kind, Omega, amplitude, multipliers) of the
frequency responses of the 27 Table 6.1 cases over Omega 0.3..3 in both
equation variants, and the numbers of the default report's data.json.
Run from the repository root:  python tests/golden/make_golden.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

import cranksynth as cs


def points(br) -> list:
    return [{"kind": sp.kind, "omega": sp.omega, "amplitude": sp.amplitude,
             "multipliers": [[float(m.real), float(m.imag)] for m in sp.multipliers]}
            for sp in br.special_points]


def main() -> None:
    out = {"cases": {}}
    for variant in ("printed", "consistent"):
        for n in range(1, 28):
            br = cs.frequency_response(cs.case(n, variant=variant), omega=(0.3, 3.0))
            out["cases"][f"{variant}/{n}"] = points(br)
            print(variant, n, [(p["kind"], round(p["omega"], 7)) for p in out["cases"][f"{variant}/{n}"]],
                  file=sys.stderr)
    from cranksynth.study import run_study

    res = run_study({"variant": "printed"}, quick=False, progress=False)
    keep = {}
    d = res.data
    keep["response.special_points"] = [{"kind": p["kind"], "omega": p["omega"], "amplitude": p["amplitude"]}
                                       for p in d["response"]["special_points"]]
    keep["operating"] = {k: d["operating"][k] for k in ("omega", "amplitude", "spectral_radius")}
    keep["operating.harmonics"] = [h["amplitude"] for h in d["operating"]["harmonics"]]
    keep["instability"] = {"width": d["instability"]["width"], "pd1": d["instability"]["pd1"]["omega"],
                           "pd2": d["instability"]["pd2"]["omega"]}
    keep["tongue.tip"] = {"omega": d["tongue"]["tip"]["omega"], "value": d["tongue"]["tip"]["value"]}
    keep["superharmonic"] = [{"order": c["order"], "amplitude": c["amplitude"], "at_design": c["at_design"]}
                             for c in d["superharmonic"]["curves"]]
    keep["pd_branches"] = [[{"kind": p["kind"], "omega": p["omega"]} for p in b["special_points"]]
                           for b in d["pd_branches"]["branches"]]
    keep["optimization"] = {"objective": d["optimization"]["objective"],
                            "design": d["optimization"]["design"]}
    out["report"] = keep
    Path(__file__).with_name("special_points.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()

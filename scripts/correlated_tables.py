"""Tables of docs/correlated.md from `micropatterns evaluate` runs.

    .venv/bin/python scripts/correlated_tables.py out/corr [color_rmse_srgb|color_rmse]

expects DIR/<input>-<filter>[-sub]/metrics.json for input in camo, phasor, preset, filter in
diagonal, correlated ("-sub": --subtexel-covariance).
"""

import json
import sys
from pathlib import Path


def load(d, name):
    p = Path(d) / name / "metrics.json"
    return json.loads(p.read_text()) if p.exists() else None


def main(d, metric="color_rmse_srgb"):
    for inp in ("camo", "phasor", "preset"):
        runs = {k: load(d, f"{inp}-{k}") for k in ("diagonal", "correlated", "diagonal-sub", "correlated-sub")}
        if runs["diagonal"] is None or runs["correlated"] is None:
            continue
        print(f"\n#### {inp} ({metric})\n")
        print("| f | exact_exact diag | corr | ratio | approx_approx diag | corr | ratio "
              "| diag+sub | corr+sub | corr+sub / diag+sub | corr+sub / diag | exact_approx ratio | approx_exact ratio |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        rows = {k: {r["footprint"]: r[metric] for r in v["rows"]} for k, v in runs.items() if v}
        for f in sorted(rows["diagonal"]):
            D, C = rows["diagonal"][f], rows["correlated"][f]
            cells = [f"{D['exact_exact']:.4f}", f"{C['exact_exact']:.4f}", f"{C['exact_exact'] / D['exact_exact']:.2f}",
                     f"{D['approx_approx']:.4f}", f"{C['approx_approx']:.4f}",
                     f"{C['approx_approx'] / D['approx_approx']:.2f}"]
            if "diagonal-sub" in rows and "correlated-sub" in rows:
                DS, CS = rows["diagonal-sub"][f], rows["correlated-sub"][f]
                cells += [f"{DS['approx_approx']:.4f}", f"{CS['approx_approx']:.4f}",
                          f"{CS['approx_approx'] / DS['approx_approx']:.2f}",
                          f"{CS['approx_approx'] / D['approx_approx']:.2f}"]
            else:
                cells += ["-", "-", "-", "-"]
            cells += [f"{C['exact_approx'] / D['exact_approx']:.2f}", f"{C['approx_exact'] / D['approx_exact']:.2f}"]
            print(f"| {f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(*sys.argv[1:])

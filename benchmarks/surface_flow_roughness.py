"""What rougher ``surface_flow`` tops cost: the settling tolerance (``Constants.tolerance``,
the restricted solid-on-solid rule) raised for both species from the fitted constants,
scored as the study scores it (held-out seed 3 against the reference's three seeds),
with the mean slope angle of the model's surfaces beside the reference's; then the Fig. 9
flank angles (mean of the fit's six seeds) against pymunk ``full``'s, as the fit reads them.

The study finds the model's surfaces smoother than ``full``'s across the whole width
(``surface_slopes.py``); this asks whether the one roughening rule the model has closes
that gap without opening others. Run from the repository root on the reference sweep's
results (``sweeps/speed-vs-error-reference.toml``)::

    PYTHONPATH=. python benchmarks/surface_flow_roughness.py R --tolerance 0 1 2 3 \\
        > benchmarks/results/surface_flow_roughness.md
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from calibrate_surface_flow import Study, fig9_angles, fig9_targets

from sandpic.metrics import MEASURES, slope_angle
from sandpic.physics import surface_flow

KINDS = ("mountains", "halftone", "pattern")
SEEDS = (1, 2, 3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("results", type=Path, help="the reference sweep's results")
    parser.add_argument("--tolerance", type=float, nargs="+", default=[0.0, 1.0, 2.0, 3.0])
    args = parser.parse_args()
    study = Study(args.results)
    base = surface_flow.CONSTANTS
    print("| tolerance px | kind | slope: full / model, deg | " + " | ".join(MEASURES) + " |")
    print("| --- | --- | --- |" + " --- |" * len(MEASURES))
    for t in args.tolerance:
        c = dataclasses.replace(base, tolerance=(t, t))
        ratios = study.ratios(c, tuple(range(study.kinds)), (3,), SEEDS)
        for kind, by in ratios.items():
            ref = np.mean([slope_angle(study.reference[(kind, s)].surface.values) for s in SEEDS])
            model = slope_angle(study.run((kind, 3), c).surface.values)
            cells = " | ".join(f"{by[m]:.2f}" for m in MEASURES)
            print(f"| {t:g} | {KINDS[kind]} | {ref:.1f} / {model:.1f} | {cells} |", flush=True)
    targets = fig9_targets()
    frictions = sorted(targets)
    print()
    at = " / ".join(map(str, frictions))
    print(f"| tolerance px | Fig. 9 flank angle, deg, at friction {at} |")
    print("| --- | --- |")
    print(f"| full (pymunk) | {' / '.join(f'{targets[mu]:.1f}' for mu in frictions)} |")
    for t in args.tolerance:
        angles = fig9_angles(dataclasses.replace(base, tolerance=(t, t)), frictions)
        miss = max(abs(angles[mu] - targets[mu]) for mu in frictions)
        shown = " / ".join(f"{angles[mu]:.1f}" for mu in frictions)
        print(f"| {t:g} | {shown} (largest miss {miss:.1f}) |", flush=True)


if __name__ == "__main__":
    main()

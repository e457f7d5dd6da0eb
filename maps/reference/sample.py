#!/usr/bin/env python3
"""Writes the sampled reference maps of this folder from the published ones.

Usage: python3 maps/reference/sample.py SOURCE_DIR [OUT_DIR]

SOURCE_DIR holds the TUM FTM maps as CSV (`<name>_efficiency.csv`:
speed_rpm,torque_nm,efficiency, one row per in-envelope point of the 160 x 160
grid; `<name>_fullload.csv`: speed_rpm,torque_max_nm,power_max_kw). Kept: the
points on every STEP-th speed and torque of the grid (and its last ones), plus
the peak (the highest efficiency above 1 % of max speed), rows as published;
the full-load curve whole. Standard library only.
"""
import csv
import os
import sys

MAPS = ["PSM_M300_n16000_0.3", "ASM_M300_n12000_0.3"]
STEP = 7


def sample(rows):
    speeds = sorted({r[0] for r in rows}, key=float)
    torques = sorted({r[1] for r in rows}, key=float)
    on = lambda v, axis: axis.index(v) % STEP == 0 or v == axis[-1]
    max_speed = max(float(r[0]) for r in rows)
    peak = max((r for r in rows if float(r[0]) >= 0.01 * max_speed), key=lambda r: float(r[2]))
    return [r for r in rows if (on(r[0], speeds) and on(r[1], torques)) or r is peak]


def main():
    src = sys.argv[1]
    out = sys.argv[2] if len(sys.argv) > 2 else os.path.dirname(os.path.abspath(__file__))
    for name in MAPS:
        with open(os.path.join(src, f"{name}_efficiency.csv"), newline="") as f:
            header, *rows = list(csv.reader(f))
        kept = sample(rows)
        with open(os.path.join(out, f"{name}_efficiency.csv"), "w", newline="") as f:
            f.write(",".join(header) + "\n")
            f.writelines(",".join(r) + "\n" for r in kept)
        with open(os.path.join(src, f"{name}_fullload.csv"), newline="") as f:
            fullload = f.read()
        with open(os.path.join(out, f"{name}_fullload.csv"), "w", newline="") as f:
            f.write(fullload)
        print(f"{name}: {len(kept)} of {len(rows)} points")


if __name__ == "__main__":
    main()

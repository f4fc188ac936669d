#!/usr/bin/env python3
"""Compares distributed runs with the single-patch run of the same workpiece and options
(issue 5's quality rules): mean error within 5 % and interior max within 10 % of P = 1; in the
seam band (samples within R of a patch border, away from the workpiece boundary) mean at most
1.05x and max at most 1.2x of what P = 1 has in the same band.

    bench/compare_runs.py LOCAL_DIR RUN_DIR [RUN_DIR ...]

Plain Python (no numpy needed). The runs must share the seed and the sample spacing, so that
their samples.csv list the same points.
"""
import csv
import json
import sys


def samples(run):
    with open(f"{run}/samples.csv") as f:
        return list(csv.DictReader(f))


def stats(errors):
    if not errors:
        return 0.0, 0.0
    return sum(errors) / len(errors), max(errors)


def main():
    local, runs = sys.argv[1], sys.argv[2:]
    base = samples(local)
    base_rep = json.load(open(f"{local}/report.json"))
    print("| run | patches | dense mean all (%) | ratio | interior max (%) | ratio | seam mean (%) | P=1 there | ratio | seam max (%) | P=1 there | ratio | time (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    b_dense = base_rep["stats"]["dense"]["all"]["mean_abs_rel_error"]
    b_int_max = base_rep["stats"]["interior"]["max_abs_rel_error"]
    for run in runs:
        rows = samples(run)
        rep = json.load(open(f"{run}/report.json"))
        assert len(rows) == len(base), "runs with different samples"
        band = [i for i, r in enumerate(rows) if r.get("seam_band") == "1"]
        mine = [abs(float(rows[i]["rel_error"])) for i in band]
        theirs = [abs(float(base[i]["rel_error"])) for i in band]
        m1, x1 = stats(mine)
        m0, x0 = stats(theirs)
        dense = rep["stats"]["dense"]["all"]["mean_abs_rel_error"]
        int_max = rep["stats"]["interior"]["max_abs_rel_error"]
        patches = rep.get("distribution", {}).get("patches", 1)
        t = rep["timings_s"]["total"]
        print(f"| {run} | {patches} | {100*dense:.4f} | {dense/b_dense:.3f} | {100*int_max:.3f} | {int_max/b_int_max:.3f} | "
              f"{100*m1:.4f} | {100*m0:.4f} | {m1/m0 if m0 else 0:.3f} | {100*x1:.3f} | {100*x0:.3f} | {x1/x0 if x0 else 0:.3f} | {t:.1f} |")


if __name__ == "__main__":
    main()

"""Slurm array jobs: one per figure, one task per run or spectrum point (a core per replica)."""
import os
import subprocess
import sys

from granular_scripts.grids import SPECTRUM_FIGURES
from granular_scripts.store import tool


def submit_slurm(figs, g, a, store):
    """One array job per figure; returns the job ids."""
    jobdir = os.path.join(store, "slurm")
    os.makedirs(jobdir, exist_ok=True)
    ids, submitted = [], []
    for f in figs:
        # Figs. 1 and 2, 7 and 11, 8 and 9 share their runs: one array job for each set
        if f != "3" and any(g[f] is g.get(o) for o in submitted):
            print("  Fig. %s: runs shared with Fig. %s" % (f, next(o for o in submitted if g[f] is g.get(o))))
            continue
        submitted.append(f)
        n = 1 if f == "3" else len(g[f])
        script = os.path.join(jobdir, "fig%s.sbatch" % f)
        with open(script, "w") as out:
            out.write("#!/bin/bash\n#SBATCH --job-name=gl_fig%s\n#SBATCH --array=0-%d\n" % (f, n - 1))
            cpus = g[f][0]["replicas"] if f in SPECTRUM_FIGURES else 1  # a spectrum point: a core per replica
            out.write("#SBATCH --cpus-per-task=%d\n#SBATCH --output=%s/fig%s_%%a.log\n" % (cpus, jobdir, f))
            flags = "--reference " if a.reference else ("--quick " if a.quick else "")
            out.write("exec /usr/bin/python3 %s --task %s $SLURM_ARRAY_TASK_ID %s--store %s --bin %s\n"
                      % (os.path.realpath(sys.argv[0]), f, flags, a.store, os.path.dirname(tool("simulate"))))
        cmd = ["sbatch", "--parsable"] + (["--wait"] if a.wait else []) + [script]
        r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if r.returncode != 0:
            sys.exit("reproduce: sbatch %s failed: %s" % (script, r.stderr.strip()))
        ids.append(r.stdout.strip().split(";")[0])
        print("  Fig. %s: Slurm array job %s, %d task(s)%s" % (f, ids[-1], n, ", done" if a.wait else ""))
    return ids

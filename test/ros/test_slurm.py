#!/usr/bin/python3
"""scripts/reproduce --slurm against a real single-node Slurm (Debian's slurm-wlm with munge)
that the test starts on this machine and stops afterwards: the array job's tasks fill the run
store, the figure renders, and a later local render re-runs nothing; spectrum figures run one
task per point with a core per replica, figures that share their runs (7 and 11) submit them
once, and the replicas merge after the job."""
import glob
import json
import os
import shutil
import subprocess
import tempfile
import unittest

import rostest

REPO = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
SLURM = os.path.join(REPO, "scripts", "slurm_local")
REPRODUCE = os.path.join(REPO, "scripts", "reproduce")


@unittest.skipUnless(os.geteuid() == 0, "starting slurmctld/slurmd here needs root")
class Slurm(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        assert shutil.which("sbatch") and shutil.which("slurmctld"), "slurm-wlm is not installed"
        cls.tmp = tempfile.mkdtemp(prefix="gl_slurm_")
        r = subprocess.run([SLURM, "start", os.path.join(cls.tmp, "slurm")], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        cls.env = dict(os.environ, SLURM_CONF=os.path.join(cls.tmp, "slurm", "slurm.conf"))

    @classmethod
    def tearDownClass(cls):
        subprocess.run([SLURM, "stop", os.path.join(cls.tmp, "slurm")], timeout=60)

    def test_array_job_fills_the_store_and_the_figure_renders(self):
        store, out = os.path.join(self.tmp, "store"), os.path.join(self.tmp, "fig")
        r = subprocess.run(["/usr/bin/python3", REPRODUCE, "5", "--quick", "--slurm", "--wait",
                            "--store", store, "--out", out], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, timeout=600, env=self.env)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertIn("Slurm array job", r.stdout)
        runs = glob.glob(os.path.join(store, "quick", "*.json"))
        logs = glob.glob(os.path.join(store, "quick", "slurm", "fig5_*.log"))
        self.assertEqual(len(runs), 6)   # the Fig. 5 quick grid: 2 r x 3 Gamma
        self.assertEqual(len(logs), 6)   # one Slurm task each
        self.assertTrue(os.path.isfile(os.path.join(out, "fig5_quick.png")))
        # Rendering again (locally, no Slurm) finds every run and re-runs none.
        stamps = {p: os.path.getmtime(p) for p in runs}
        r = subprocess.run(["/usr/bin/python3", REPRODUCE, "5", "--quick", "--store", store, "--out", out],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=120)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(stamps, {p: os.path.getmtime(p) for p in runs})

    def test_replica_tasks_of_shared_figures_run_once_and_merge(self):
        store, out = os.path.join(self.tmp, "store2"), os.path.join(self.tmp, "fig2")
        r = subprocess.run(["/usr/bin/python3", REPRODUCE, "7", "11", "--quick", "--slurm", "--wait",
                            "--store", store, "--out", out], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, timeout=600, env=self.env)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertIn("Fig. 11: runs shared with Fig. 7", r.stdout)
        self.assertEqual(r.stdout.count("Slurm array job"), 1)
        points = glob.glob(os.path.join(store, "quick", "*_replicas2.json"))
        logs = glob.glob(os.path.join(store, "quick", "slurm", "fig7_*.log"))
        self.assertEqual(len(points), 2)  # 2 points, one task each with a core per replica
        self.assertEqual(len(logs), 2)
        self.assertEqual(len(glob.glob(os.path.join(store, "quick", "*_replicas2_r[01].bag"))), 4)
        with open(os.path.join(store, "quick", "slurm", "fig7.sbatch")) as f:
            self.assertIn("--cpus-per-task=2", f.read())
        merged = glob.glob(os.path.join(store, "quick", "*_merged_1-2654435762.json"))
        self.assertEqual(len(merged), 2)
        for m in merged:
            with open(m) as f:
                self.assertEqual(json.load(f)["replicas"], 2)
        for f in ("fig7_quick.png", "fig11_quick.png"):
            self.assertTrue(os.path.isfile(os.path.join(out, f)), f)


if __name__ == "__main__":
    rostest.rosrun("granular_langevin", "slurm", Slurm)

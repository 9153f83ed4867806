#!/usr/bin/python3
"""The quick reproduction of one 1D figure (Fig. 5) and one 2D figure (Fig. 8) agrees with the
reference values recorded in config/reference/ (the same points at the default run length):
every shared point within 4 combined standard errors, wherever the reference resolves the value
(relative error below 20 %). The quick spectra (Figs. 4, 6, 7, 11, merged from two replicas) and
profiles (Fig. 10) show the paper's findings: one master curve in 1D and in the nearly elastic 2D
gas, a smaller mu-hat and broken equipartition above lambda_c, and density inversion there."""
import glob
import json
import math
import os
import shutil
import subprocess
import tempfile
import unittest

import rostest

REPO = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
QUANTITIES = ("K_CM_over_E_K", "zeta", "P_b_scaled")


def reproduce(figures, tmp, *extra):
    return subprocess.run(["/usr/bin/python3", os.path.join(REPO, "scripts", "reproduce")] + figures +
                          ["--quick", "--store", tmp, "--out", tmp] + list(extra),
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=600)


class Reproduce(unittest.TestCase):
    def check(self, figure, reference, min_points, min_compared):
        tmp = tempfile.mkdtemp(prefix="gl_repro_")
        points = os.path.join(tmp, "quick.json")
        r = reproduce([figure], tmp, "--points", points)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.isfile(os.path.join(tmp, "fig%s_quick.png" % figure)))
        quick = json.load(open(points))["points"]
        ref = {(p["N"], p["restitution"], p["Gamma"]): p
               for p in json.load(open(os.path.join(REPO, "config", "reference", reference)))["points"]}
        shared = compared = 0
        for q in quick:
            key = (q["N"], q["restitution"], q["Gamma"])
            if key not in ref:
                continue
            shared += 1
            for name in QUANTITIES:
                a, b = q[name], ref[key][name]
                if a is None or b is None or not ref[key][name + "_err"] < 0.2 * abs(b):
                    continue  # not in this scene, or noise-dominated even at the default length
                compared += 1
                err = math.hypot(q[name + "_err"], ref[key][name + "_err"])
                self.assertLess(abs(a - b), 4 * err, "%s at %s: quick %g, reference %g +- %g" % (name, key, a, b, err))
        self.assertGreaterEqual(shared, min_points)
        self.assertGreaterEqual(compared, min_compared)

    def test_runs_from_a_package_without_the_repositorys_workspace(self):
        # The package as someone else's catkin workspace holds it: its scripts and config, no
        # .catkin_ws beside them; the binaries come from the sourced ROS environment (catkin's
        # lookup, as rosrun's), or from --bin; without either, one line says what to do.
        pkg = tempfile.mkdtemp(prefix="gl_pkg_")
        for d in ("scripts", "config"):
            shutil.copytree(os.path.join(REPO, d), os.path.join(pkg, d))
        script = os.path.join(pkg, "scripts", "reproduce")
        out = os.path.join(pkg, "out")

        def run(*extra, env=None):
            return subprocess.run(["/usr/bin/python3", script, "3", "--quick", "--out", out] + list(extra),
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=600, env=env)
        r = run()
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.isfile(os.path.join(out, "fig3_quick.png")))
        home = os.environ.get("ROS_HOME", os.path.expanduser("~/.ros"))
        self.assertTrue(glob.glob(os.path.join(home, "granular_langevin", "reproduce", "quick", "*")))
        bare = {k: v for k, v in os.environ.items() if k not in ("CMAKE_PREFIX_PATH", "ROS_PACKAGE_PATH")}
        bare["PATH"] = "/usr/bin:/bin"
        r = run("--store", os.path.join(pkg, "store"), env=bare)
        self.assertEqual(r.returncode, 1)
        self.assertIn("simulate not found: source the setup.bash", r.stderr)
        bin_dir = os.path.dirname(subprocess.run(["catkin_find", "--first-only", "--libexec", "granular_langevin",
                                                  "simulate"], stdout=subprocess.PIPE, text=True).stdout.strip())
        r = run("--store", os.path.join(pkg, "store"), "--bin", bin_dir, env=bare)
        self.assertEqual(r.returncode, 0, r.stderr)

    def test_quick_fig5_agrees_with_the_reference(self):
        self.check("5", "fig5_full.json", 6, 15)

    def test_quick_fig8_agrees_with_the_reference(self):
        self.check("8", "fig8_reference.json", 4, 4)

    def test_quick_spectra_and_profiles_show_the_papers_findings(self):
        tmp = tempfile.mkdtemp(prefix="gl_repro_")
        r = reproduce(["4", "6", "7", "10", "11"], tmp)
        self.assertEqual(r.returncode, 0, r.stderr)
        for f in ("4", "6", "7", "10", "11"):
            self.assertTrue(os.path.isfile(os.path.join(tmp, "fig%s_quick.png" % f)), f)
        store = os.path.join(tmp, "quick")
        merged = [json.load(open(p)) for p in glob.glob(os.path.join(store, "*_merged_*.json"))]
        self.assertEqual(len(merged), 7)  # 3 points in Fig. 4, 2 in Fig. 6, 2 in Figs. 7 and 11
        for m in merged:
            self.assertEqual(m["replicas"], 2)
            self.assertTrue(m["ok"], m.get("message"))
            fit = m["fits"][0]
            if m["spectrum"]["dimension"] == 1:  # Fig. 4: one master curve near the paper's (2.0, 1.5)
                self.assertTrue(1.2 < fit["mu_hat"] < 2.5 and 1.2 < fit["omega_hat"] < 1.8, fit)
            elif m["lambda"] < 1.0656859208:  # Fig. 6: the same curve, and equipartition
                self.assertGreater(fit["mu_hat"], 1.2, fit)
                self.assertLess(abs(m["K_CM_over_kT_half"] - 1), 4 * m["K_CM_over_kT_half_err"], m["K_CM_over_kT_half"])
            else:  # Figs. 7 and 11: mu-hat well below 2 (the paper: 0.6), equipartition broken
                self.assertLess(fit["mu_hat"] + 3 * fit["mu_hat_err"], 1.2, fit)
                self.assertGreater(m["K_CM_over_kT_half"] - 1, 3 * m["K_CM_over_kT_half_err"], m["K_CM_over_kT_half"])
        # the merged record is its two replicas' records together (equal lengths per point)
        points = [json.load(open(p)) for p in glob.glob(os.path.join(store, "*_replicas2.json"))]
        self.assertEqual(len(points), 7)  # one simulate --replicas 2 process per point
        replica_samples = [p["samples"] for j in points for p in j["replica_summaries"]]
        self.assertEqual(len(replica_samples), 14)
        for m in merged:
            self.assertEqual(m["samples"] % 2, 0)
            self.assertGreaterEqual(replica_samples.count(m["samples"] // 2), 2, m["samples"])
        # --stored renders from what is there and names the rest: Fig. 8 has no runs here yet
        before = set(os.listdir(store))
        r = reproduce(["8"], tmp, "--stored")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.count("not in the store yet"), 4, r.stdout)
        self.assertEqual(set(os.listdir(store)), before)  # nothing was run
        # The 3D figures' grids (3 thermal-wall points, 2 plate points quick), none stored yet:
        # named, nothing drawn, nothing run.
        r = reproduce(["3d-9", "3d-4"], tmp, "--stored")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.count("not in the store yet"), 5, r.stdout)
        self.assertEqual(r.stdout.count("nothing rendered"), 2, r.stdout)
        self.assertFalse(glob.glob(os.path.join(tmp, "fig3d-*")))
        self.assertEqual(set(os.listdir(store)), before)
        # Fig. 10 again from the store (nothing re-runs), for its plotted values
        points = os.path.join(tmp, "fig10.json")
        r = reproduce(["10"], tmp, "--points", points)
        self.assertEqual(r.returncode, 0, r.stderr)
        profiles = json.load(open(points))["points"]
        self.assertEqual(len(profiles), 3)
        for p in profiles:
            rise = p["peak_packing_fraction"] - p["wall_packing_fraction"]
            err = math.hypot(p["peak_err"], p["wall_err"])
            if p["lambda"] > 2.0:  # density inversion: the densest layer floats far above the wall
                self.assertGreater(p["peak_z_hat"], 100, p)
                self.assertGreater(rise, 5 * err, p)
            elif p["lambda"] < 1.0:  # below lambda_c: no layer denser than the wall's
                self.assertLess(rise, 4 * err, p)

if __name__ == "__main__":
    rostest.rosrun("granular_langevin", "reproduce", Reproduce)

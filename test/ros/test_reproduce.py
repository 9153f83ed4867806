#!/usr/bin/python3
"""The quick reproduction of one 1D figure (Fig. 5) and one 2D figure (Fig. 8) agrees with the
reference values recorded in config/reference/ (the same points at the default run length):
every shared point within 4 combined standard errors, wherever the reference resolves the value
(relative error below 20 %)."""
import json
import math
import os
import subprocess
import tempfile
import unittest

import rostest

REPO = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
QUANTITIES = ("K_CM_over_E_K", "zeta", "P_b_scaled")


class Reproduce(unittest.TestCase):
    def check(self, figure, reference, min_points, min_compared):
        tmp = tempfile.mkdtemp(prefix="gl_repro_")
        points = os.path.join(tmp, "quick.json")
        r = subprocess.run(["/usr/bin/python3", os.path.join(REPO, "scripts", "reproduce"), figure, "--quick",
                            "--store", tmp, "--out", tmp, "--points", points],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=600)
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

    def test_quick_fig5_agrees_with_the_reference(self):
        self.check("5", "fig5_full.json", 6, 15)

    def test_quick_fig8_agrees_with_the_reference(self):
        self.check("8", "fig8_reference.json", 4, 4)


if __name__ == "__main__":
    rostest.rosrun("granular_langevin", "reproduce", Reproduce)

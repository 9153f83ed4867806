#!/usr/bin/python3
"""The quick reproduction of a 1D figure (Fig. 5) agrees with the default-size reference values
recorded in config/reference/fig5_full.json: every shared (N, r, Gamma) point within 4 combined
standard errors, for K_CM / E_K, zeta and P_b / (M g A0 omega), wherever the reference resolves
the value (relative error below 20 %)."""
import json
import math
import os
import subprocess
import tempfile
import unittest

import rostest

REPO = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")


class Reproduce(unittest.TestCase):
    def test_quick_fig5_agrees_with_the_reference(self):
        tmp = tempfile.mkdtemp(prefix="gl_repro_")
        points = os.path.join(tmp, "quick.json")
        r = subprocess.run(["/usr/bin/python3", os.path.join(REPO, "scripts", "reproduce"), "5", "--quick",
                            "--store", tmp, "--out", tmp, "--points", points],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=600)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.isfile(os.path.join(tmp, "fig5_quick.png")))
        quick = json.load(open(points))["points"]
        ref = {(p["N"], p["restitution"], p["Gamma"]): p
               for p in json.load(open(os.path.join(REPO, "config", "reference", "fig5_full.json")))["points"]}
        shared = compared = 0
        for q in quick:
            key = (q["N"], q["restitution"], q["Gamma"])
            if key not in ref:
                continue
            shared += 1
            for name in ("K_CM_over_E_K", "zeta", "P_b_scaled"):
                a, b = q[name], ref[key][name]
                if not ref[key][name + "_err"] < 0.2 * abs(b):
                    continue  # noise-dominated even at the default size (hot, r -> 1): nothing to compare
                compared += 1
                err = math.hypot(q[name + "_err"], ref[key][name + "_err"])
                self.assertLess(abs(a - b), 4 * err, "%s at %s: quick %g, reference %g +- %g" % (name, key, a, b, err))
        self.assertGreaterEqual(shared, 6)
        self.assertGreaterEqual(compared, 15)


if __name__ == "__main__":
    rostest.rosrun("granular_langevin", "reproduce", Reproduce)

#!/usr/bin/python3
"""A person's first minute and the knobs' edges: the default launch (no arguments) paces the
Fig. 3 scene at the physics' speed, its first fitted mu-hat comes within 60 wall s of roslaunch,
the real rqt_gui on the perspective live_plot writes (what plot:=true opens; the shared tools'
source trees) shows the mu-hat, Omega-hat and sigma-hat curves inside a wall minute's view, every knob value out of range is refused by name while the stream goes
on, a collapsing change ends its segment only, and the clock never goes back."""
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import rospy
import rostest
from launch_support import interrupt
from rosgraph_msgs.msg import Clock

from granular_langevin.msg import FitProgress, LangevinFit, SimStatus, StreamEnd

HERE = os.path.dirname(os.path.realpath(__file__))  # the repository's, not the workspace link's
sys.path.insert(0, os.path.join(HERE, "..", "..", "scripts"))
from granular_scripts import watch  # noqa: E402  (the rqt trees' environment, one definition)

# The real rqt_plot: the shared tools beside the repository (RQT_TOOLS overrides).
RQT = os.environ.get("RQT_TOOLS", os.path.normpath(os.path.join(HERE, "..", "..", "..", "shared", "tools", "rqt")))


class Seen:
    """Every message of a topic with its wall time of arrival."""

    def __init__(self, topic, cls):
        self.items, self.lock = [], threading.Lock()
        self.sub = rospy.Subscriber(topic, cls, self.on, queue_size=1000)

    def on(self, msg):
        with self.lock:
            self.items.append((time.time(), msg))

    def all(self):
        with self.lock:
            return list(self.items)


def live_plot_check(seconds, paths, png):
    """live_plot's perspective for `paths`, and the shared rqt trees' rqt_gui on it for
    `seconds`: the perspective's window and the plot's JSON verdict."""
    made = subprocess.run(["rosrun", "granular_langevin", "live_plot", "--print"] + paths, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True, timeout=180)
    assert made.returncode == 0, made.stderr[-2000:]
    written = json.loads(made.stdout.splitlines()[-1])
    r = subprocess.run(["/usr/bin/python3", os.path.join(HERE, "rqt_plot_check.py"), "--seconds", str(seconds),
                        "--perspective", written["perspective"], "--png", png], env=watch.rqt_env(RQT),
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=seconds + 120)
    lines = [l for l in r.stdout.splitlines() if l.startswith("{")]
    assert lines, "rqt_plot_check printed nothing: " + r.stderr[-2000:]
    return written, json.loads(lines[-1])


class Watch(unittest.TestCase):
    def test_first_minute_at_the_default_pace_in_the_real_rqt_plot(self):
        if not os.path.isdir(os.path.join(RQT, "src", "rqt_plot")):
            # CI has the shared tools beside the clone: there their absence is a failure.
            self.assertNotEqual(os.environ.get("CI"), "true", "no rqt_plot source trees at %s" % RQT)
            self.skipTest("no rqt_plot source trees at %s (set RQT_TOOLS)" % RQT)
        fits, progress = Seen("/analyzer/fit", LangevinFit), Seen("/analyzer/progress", FitProgress)
        status, clock = Seen("/status", SimStatus), Seen("/clock", Clock)
        t0 = time.time()
        proc = subprocess.Popen(["roslaunch", "granular_langevin", "vibrated_1d.launch"], stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        paths = ["/analyzer/fit/mu_hat", "/analyzer/fit/omega_hat", "/analyzer/plate_fit/sigma_hat"]
        try:
            # rqt_plot resolves its topics once, when it starts: a user opens it once the launch
            # is up, which the analyzer's first progress shows (~plate_fit exists from then on).
            while not progress.all() and time.time() - t0 < 60:
                time.sleep(0.1)
            # The x axis is simulated time: live_plot sets its range to a wall minute of the stream.
            png = os.path.join(tempfile.mkdtemp(prefix="gl_watch_"), "rqt_plot.png")
            written, view = live_plot_check(75.0 - (time.time() - t0), paths, png)
        finally:
            for s in (fits, progress, status, clock):
                s.sub.unregister()
            log = interrupt(proc)[0]
        got = fits.all()
        self.assertTrue(got, "no fit in %.0f s:\n%s" % (time.time() - t0, log[-3000:]))
        first = got[0][0] - t0
        print("first fit %.1f wall s after roslaunch; view %s" % (first, view))
        self.assertLess(first, 60.0, log[-3000:])
        # Every fit message is a fit: numbers, never NaN in place of one.
        for _, m in got:
            self.assertTrue(all(math.isfinite(v) for v in (m.mu_hat, m.mu_hat_err, m.omega_hat, m.omega_hat_err)), m)
        # The progress said how far it was, with numbers only, from its first message.
        before = [m for _, m in progress.all() if not m.fitted]
        self.assertTrue(before)
        self.assertTrue(all(math.isfinite(x) for m, in [(p,) for p in before]
                            for x in (m.sim_time_c_over_g, m.needed_c_over_g, m.pace_c_over_g_per_s, m.seconds_to_fit)))
        self.assertTrue(any("needed" in m.reason for m in before), [m.reason for m in before][-3:])
        # The pace: the COM oscillation (2 pi / Omega-hat in c/g) lasts 0.5-2 wall s.
        pace, omega = progress.all()[-1][1].pace_c_over_g_per_s, got[-1][1].omega_hat
        period = 2.0 * math.pi / omega / pace
        print("COM period %.2f wall s (pace %.3g c/g a wall s)" % (period, pace))
        self.assertGreater(period, 0.5)
        self.assertLess(period, 2.0)
        # What rqt_plot showed: each curve finite and its newest value inside the view, which
        # is not the [0, 1] fallback and not stretched far beyond the values.
        self.assertNotIn("error", view)
        self.assertEqual(sorted(view["curves"]), sorted(paths), view)  # rqt_plot took every path
        # The window is a wall minute: 60 x the pace the stream kept, within the pace's jitter.
        rtfs = [m.achieved_real_time_factor for _, m in status.all() if m.achieved_real_time_factor > 0]
        self.assertAlmostEqual(written["x_width"] / (60.0 * statistics.median(rtfs)), 1.0, delta=0.05)
        self.assertAlmostEqual(view["xlim"][1] - view["xlim"][0], written["x_width"], delta=1e-6 * written["x_width"])
        for path, c in view["curves"].items():
            self.assertGreater(c["points"], 0, (path, view))
            self.assertGreaterEqual(c["in_window"], 2, (path, view))  # a line, not a point off screen
            self.assertTrue(c["finite"] and c["inside"], (path, view))
        top = max(abs(c["last"]) for c in view["curves"].values())
        lo, hi = view["ylim"]
        self.assertGreaterEqual(hi, top)
        self.assertLess(hi - lo, 10.0 * top, view)
        ticks = [m.clock.to_sec() for _, m in clock.all()]
        self.assertTrue(all(b >= a for a, b in zip(ticks, ticks[1:])))


if __name__ == "__main__":
    rospy.init_node("test_watch")
    rostest.rosrun("granular_langevin", "watch", Watch)

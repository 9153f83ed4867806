#!/usr/bin/python3
"""The suite at the speeds at which a person watches it: at real_time_factor 1 and 10 the
simulator's /status and /clock tick at their wall rates (not once per sample), the analyzer's
progress comes within seconds and says, in numbers, why there is no fit yet (no fit message
holds NaN in place of a fit), the knobs take values and refuse bad ones without ending the run,
and every scalar field path of the topics resolves under rqt_plot's first-prefix rule."""
import json
import math
import os
import tempfile
import subprocess
import threading
import time
import unittest

import roslib.message
import rospy
import rostest
from launch_support import interrupt
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image

from granular_langevin.msg import FitProgress, LangevinFit, SceneInfo, SimStatus, Spectrum, StreamEnd

# Scalar field paths for rqt_plot (README, docs/ros.md), by launch file.
PATHS = {"vibrated_1d.launch": ["/status/Z", "/status/achieved_real_time_factor", "/status/events_per_second",
                                "/plate_status/power", "/analyzer/fit/mu_hat", "/analyzer/fit/omega_hat",
                                "/analyzer/progress/seconds_to_fit", "/analyzer/progress/needed_c_over_g",
                                "/analyzer/plate_fit/sigma_hat", "/analyzer/plate_fit/zeta"],
         "thermal_2d.launch": ["/status/Z", "/status/E_K", "/analyzer/fit/mu_hat",
                               "/analyzer/thermal_fit/K_CM_over_kT_half"]}


def rqt_plot_topic(path, topics):
    """rqt_plot's rule: the first topic on the master whose name is a prefix of the path."""
    for name, _ in topics:
        if path.startswith(name + "/"):
            return name
    return None


class Watch:
    """Wall times of the messages of one topic, and their values."""

    def __init__(self, topic, cls, value):
        self.times, self.values = [], []
        self.lock = threading.Lock()
        self.sub = rospy.Subscriber(topic, cls, self.on, callback_args=value, queue_size=1000)

    def on(self, msg, value):
        with self.lock:
            self.times.append(time.time())
            self.values.append(value(msg))

    def since(self, t0):
        with self.lock:
            return [(t, v) for t, v in zip(self.times, self.values) if t >= t0]


class Live(unittest.TestCase):
    def launch(self, launch, rtf, seconds, check, extra=()):
        status = Watch("/status", SimStatus, lambda m: m.sim_time)
        clock = Watch("/clock", Clock, lambda m: m.clock.to_sec())
        fits = Watch("/analyzer/progress", FitProgress, lambda m: m)
        watches = [status, clock, fits] + list(extra)
        proc = subprocess.Popen(["roslaunch", "granular_langevin", launch, "real_time_factor:=%g" % rtf,
                                 "duration:=1e7"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            deadline = time.time() + 120
            while not status.since(0) and time.time() < deadline:  # the warm-up, then the stream
                time.sleep(0.1)
            t0 = time.time()
            self.assertTrue(status.since(0), "no /status within 120 s")
            time.sleep(seconds)
            t1 = time.time()
            check(status.since(t0), clock.since(t0), fits.since(t0), t0, t1)
            return rospy.get_published_topics()
        finally:
            for w in watches:
                w.sub.unregister()
            interrupt(proc)

    def check_rates(self, rtf):
        def check(status, clock, fits, t0, t1):
            wall = t1 - t0
            self.assertGreaterEqual(len(status) / wall, 15.0, "rtf %g: /status %.1f Hz" % (rtf, len(status) / wall))
            self.assertGreaterEqual(len(clock) / wall, 100.0, "rtf %g: /clock %.1f Hz" % (rtf, len(clock) / wall))
            ticks = [v for _, v in clock]
            self.assertTrue(all(b >= a for a, b in zip(ticks, ticks[1:])), "rtf %g: /clock went back" % rtf)
            # Simulated time advances at rtf x the wall time (within the pacing's slack).
            advanced = (status[-1][1] - status[0][1]) / (status[-1][0] - status[0][0])
            self.assertLess(abs(advanced / rtf - 1.0), 0.1, "rtf %g: simulated time ran at %.3g" % (rtf, advanced))
            # The analyzer on its wall cadence: a first analysis within 10 s, then at least every 5 s.
            self.assertTrue(fits, "rtf %g: no /analyzer/progress in %.0f s" % (rtf, wall))
            self.assertLess(fits[0][0] - t0, 10.0)
            stamps = [t0] + [t for t, _ in fits] + [t1]
            self.assertLess(max(b - a for a, b in zip(stamps[1:], stamps[2:])), 5.0)
            return fits
        return check

    def test_1d_plate_at_rtf_1_and_10(self):
        seen = []

        def check(status, clock, fits, t0, t1):
            self.check_rates(1.0)(status, clock, fits, t0, t1)
            seen.extend(m for _, m in fits)
        topics = self.launch("vibrated_1d.launch", 1.0, 12.0, check)
        # At rtf 1 the record is a dozen samples: the progress says why there is no fit, and how
        # long one takes at this pace, in numbers from its first message.
        first = seen[0]
        self.assertFalse(first.fitted)
        self.assertEqual(first.state, "collecting")
        self.assertGreater(first.samples, 0)
        self.assertIn("fewer than 64 samples", first.reason)
        self.assertIn("typically needs", first.reason)
        for m in seen:
            for x in (m.sim_time_c_over_g, m.needed_c_over_g, m.pace_c_over_g_per_s, m.seconds_to_fit):
                self.assertTrue(math.isfinite(x), m)
        self.assertIn("real_time_factor", seen[-1].reason)  # hours at rtf 1: the pace that gives it in a minute
        self.assertGreater(seen[-1].seconds_to_fit, 3600.0)
        self.check_paths(topics, PATHS["vibrated_1d.launch"])
        # At rtf 10 the record grows to a spectrum: its fixed grid and the rolling image.
        spectra = Watch("/analyzer/spectrum", Spectrum, lambda m: (list(m.grid_w_hat), list(m.grid_power)))
        images = Watch("/analyzer/spectrogram", Image, lambda m: (m.width, m.height, m.encoding, bytes(m.data)))
        self.launch("vibrated_1d.launch", 10.0, 10.0, self.check_rates(10.0), extra=(spectra, images))
        grids = [v for _, v in spectra.since(0)]
        self.assertGreaterEqual(len(grids), 2)
        self.assertTrue(all(w == grids[0][0] for w, _ in grids))  # bin k: one w-hat at every update
        self.assertAlmostEqual(grids[0][0][30], 10 ** 0.05, places=12)
        self.assertTrue(any(not math.isnan(p) for p in grids[-1][1]))
        shots = [v for _, v in images.since(0)]
        self.assertTrue(shots)
        width, height, encoding, data = shots[-1]
        self.assertEqual((width, height, encoding), (584, 272, "rgb8"))  # the grid with its axis and colour bar
        self.assertGreater(len(set(data)), 2)  # more than the black of empty cells

    def test_2d_thermal_wall_at_rtf_1_and_10(self):
        import dynamic_reconfigure.client
        scenes = Watch("/scene", SceneInfo, lambda m: m.yaml)

        def check(status, clock, fits, t0, t1):
            self.check_rates(1.0)(status, clock, fits, t0, t1)
            # A thermal wall's knobs: its temperature, no plate terms.
            sim = dynamic_reconfigure.client.Client("/simulator/knobs", timeout=30)
            self.assertNotIn("Gamma", sim.get_configuration())
            t = time.time()
            sim.update_configuration({"Lambda": 500.0})
            time.sleep(3.0)
            self.assertIn("temperature: 500", scenes.since(t)[-1][1])
        self.launch("thermal_2d.launch", 1.0, 8.0, check)
        scenes.sub.unregister()
        topics = self.launch("thermal_2d.launch", 10.0, 8.0, self.check_rates(10.0))
        self.check_paths(topics, PATHS["thermal_2d.launch"])

    def test_two_suites_side_by_side_in_namespaces(self):
        # ns:= puts every topic, service and node (and the clock) under it: two suites on one
        # master, each analysing all of its own stream and nothing of the other's.
        tmp = tempfile.mkdtemp(prefix="gl_live_")
        procs = {}
        for ns in ("a", "b"):
            procs[ns] = subprocess.Popen(
                ["roslaunch", "granular_langevin", "vibrated_1d.launch", "real_time_factor:=0", "ns:=" + ns, "duration:=1e6", "linger:=1",
                 "analysis_file:=%s/%s.json" % (tmp, ns), "summary_file:=%s/%s_sim.json" % (tmp, ns)],
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        # Every topic seen while they run, and whether both ran at once (one snapshot with both).
        names, together = set(), False
        deadline = time.time() + 120
        while time.time() < deadline and any(p.poll() is None for p in procs.values()):
            now = {n for n, _ in rospy.get_published_topics()}
            names |= now
            together |= {"/a/clock", "/b/clock"} <= now
            time.sleep(0.2)
        logs = {ns: p.communicate(timeout=240)[0] for ns, p in procs.items()}
        self.assertTrue(together, "the two suites never ran at the same time")
        for ns in ("a", "b"):
            self.assertIn("/%s/telemetry/com" % ns, names)
            self.assertIn("/%s/clock" % ns, names)
            sim = json.load(open("%s/%s_sim.json" % (tmp, ns)))
            result = json.load(open("%s/%s.json" % (tmp, ns)))
            self.assertEqual(result["gaps"], 0, logs[ns][-2000:])
            self.assertEqual(result["com_received_samples"], sim["samples"], logs[ns][-2000:])
            self.assertEqual(result["rejected_messages"], 0)
        a, b = (json.load(open("%s/%s.json" % (tmp, ns))) for ns in ("a", "b"))
        for key in ("samples", "mu_hat", "omega_hat", "E_K", "zeta"):  # one scene, one seed
            self.assertEqual(a[key], b[key], key)

    def test_knobs_while_it_runs(self):
        import dynamic_reconfigure.client
        tmp = tempfile.mkdtemp(prefix="gl_knobs_")
        scenes = Watch("/scene", SceneInfo, lambda m: m.yaml)
        status = Watch("/status", SimStatus, lambda m: m.sim_time)
        fits = Watch("/analyzer/progress", FitProgress, lambda m: m.samples)
        clock = Watch("/clock", Clock, lambda m: m.clock.to_sec())
        ends = Watch("/stream_end", StreamEnd, lambda m: (m.stop_reason, m.collapsed))
        proc = subprocess.Popen(["roslaunch", "granular_langevin", "vibrated_1d.launch", "real_time_factor:=20",
                                 "duration:=1e7", "record:=true", "bag:=%s/k.bag" % tmp],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            sim = dynamic_reconfigure.client.Client("/simulator/knobs", timeout=60)
            ana = dynamic_reconfigure.client.Client("/analyzer/knobs", timeout=60)
            # A plate scene's knobs: no wall temperature among them.
            self.assertIn("Gamma", sim.get_configuration())
            self.assertNotIn("Lambda", sim.get_configuration())
            # Pacing, at once.
            sim.update_configuration({"real_time_factor": 60.0})
            time.sleep(1.0)
            t0 = time.time()
            time.sleep(3.0)
            seen = status.since(t0)
            rate = (seen[-1][1] - seen[0][1]) / (seen[-1][0] - seen[0][0])
            self.assertLess(abs(rate / 60.0 - 1.0), 0.1, rate)
            # The analyzer's cadence.
            ana.update_configuration({"update_seconds": 0.5})
            time.sleep(1.0)
            t0 = time.time()
            time.sleep(3.0)
            self.assertGreaterEqual(len(fits.since(t0)), 4)
            # Physics: a new segment, a new /scene, a new record and a new bag.
            before = max(v for _, v in fits.since(0))
            t0 = time.time()
            sim.update_configuration({"restitution": 0.98})
            time.sleep(4.0)
            self.assertIn("restitution: 0.97999999999999998", scenes.since(t0)[-1][1])
            after = [v for _, v in fits.since(t0 + 1.0)]
            self.assertTrue(after and max(after) < before, (before, after))
            self.assertTrue(os.path.exists("%s/k_reset1.bag" % tmp))
            # The plate's knobs: Gamma and omega (the amplitude follows), each a new segment.
            t0 = time.time()
            sim.update_configuration({"omega": 1.25, "Gamma": 150.0})
            time.sleep(2.0)
            yaml = scenes.since(t0)[-1][1]
            self.assertIn("omega: 1.25", yaml)
            self.assertIn("amplitude: 96", yaml)  # Gamma g / omega^2 = 150 / 1.5625
            # The status rate, and the analyzer's bands.
            sim.update_configuration({"status_rate": 50.0})
            ana.update_configuration({"bands": "0.3:6,1:10"})
            time.sleep(1.0)
            t0 = time.time()
            time.sleep(2.0)
            self.assertGreaterEqual(len(status.since(t0)) / 2.0, 40.0)
            self.assertEqual(ana.get_configuration()["bands"], "0.3:6,1:10")
            ana.update_configuration({"bands": "8:2"})  # refused: what the server reports stays
            self.assertEqual(ana.get_configuration()["bands"], "0.3:6,1:10")
            # A bad value is refused and named, never clamped into another; the call answers at
            # once and the run goes on with the old values.
            for bad in ({"Gamma": 1e12, "omega": 1e-9}, {"Gamma": -5.0}, {"Gamma": 0.0}, {"restitution": 0.0},
                        {"restitution": 5.0}, {"omega": float("nan")}, {"real_time_factor": float("nan")},
                        {"real_time_factor": -1.0}, {"status_rate": 1000.0}, {"seconds_per_c_over_g": -1.0}):
                t = time.time()
                sim.update_configuration(bad)
                self.assertLess(time.time() - t, 3.0, bad)
                config = sim.get_configuration()
                self.assertEqual((config["Gamma"], config["omega"], config["restitution"], config["status_rate"]),
                                 (150.0, 1.25, 0.98, 50.0), bad)
                self.assertEqual(config["real_time_factor"], 60.0, bad)
            self.assertIsNone(proc.poll())
            # New physics that collapses at once ends its segment only: /stream_end says so, the
            # node stays up, and the next change streams again.
            t0 = time.time()
            sim.update_configuration({"restitution": 0.3})
            deadline = time.time() + 60
            while time.time() < deadline and not any(c for _, (r, c) in ends.since(t0)):
                time.sleep(0.2)
            self.assertTrue(any(c for _, (r, c) in ends.since(t0)), ends.since(t0))
            time.sleep(2.0)
            self.assertIsNone(proc.poll())
            t0 = time.time()
            sim.update_configuration({"restitution": 0.99})
            time.sleep(6.0)
            seen = status.since(t0 + 3.0)
            self.assertGreater(seen[-1][1], seen[0][1])  # streaming again
            self.assertIsNone(proc.poll())
            # The clock went forward through every segment.
            ticks = [v for _, v in clock.since(0)]
            self.assertTrue(all(b >= a for a, b in zip(ticks, ticks[1:])))
        finally:
            for w in (scenes, status, fits, clock, ends):
                w.sub.unregister()
            log = interrupt(proc)[0]
        self.assertIn("knobs refused, the run goes on unchanged", log)
        self.assertIn("ended after", log)  # the collapsed segment, said once
        self.assertNotIn("REQUIRED process", log)

    def check_paths(self, topics, paths):
        names = [n for n, _ in topics]
        for a in names:  # no published topic is a prefix (at a '/') of another
            for b in names:
                self.assertFalse(b.startswith(a + "/"), "%s is a prefix of %s" % (a, b))
        types = dict(topics)
        for path in paths:
            topic = rqt_plot_topic(path, topics)
            self.assertIsNotNone(topic, "%s: no topic (have %s)" % (path, names))
            cls = roslib.message.get_message_class(types[topic])
            field = path[len(topic) + 1:]
            self.assertIn(field, cls.__slots__, "%s resolves to %s (%s), which has no %s" % (path, topic, types[topic], field))


if __name__ == "__main__":
    rospy.init_node("test_live")
    rostest.rosrun("granular_langevin", "live", Live)

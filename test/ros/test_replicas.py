#!/usr/bin/python3
"""replicas:=K through roslaunch: replica k streams the trajectory `simulate --seed` gives for its
derived seed, the analyzer's live merge equals analyze_bag of two single runs' bags, its error bars
are those of K times the data, and at real_time_factor 10 every replica is paced, a reset rolls
every replica's bag, and the topics stay prefix-free for rqt_plot."""
import json
import math
import os
import subprocess
import tempfile
import threading
import time
import unittest

import rospy
import rostest
from launch_support import interrupt
import rosbag
from std_srvs.srv import Trigger

from granular_langevin.msg import ComTelemetry, FitProgress, LangevinFit, PlateFit, SimStatus

SCENE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "config", "scenes",
                     "vibrated_1d_fig3.yaml")
SEED_1 = (1 + 2654435761) % (2 ** 53 + 1)  # core::replica_seed(1, 1): replica 1 of the scene's seed 1
DURATION = 4e4  # each replica: T c/g ~ 300, enough for mu-hat and Omega-hat in 0.2:8


def run(args, timeout=300):
    r = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=timeout, text=True)
    return r


class Replicas(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_replicas", anonymous=True)

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="gl_replicas_")

    def path(self, name):
        return os.path.join(self.tmp, name)

    def analyze(self, *bags):
        r = run(["rosrun", "granular_langevin", "analyze_bag"] + list(bags) + ["--json"])
        self.assertEqual(r.returncode, 0, r.stderr)
        return json.loads(r.stdout)

    def test_an_analyzer_waiting_for_replicas_that_never_stream_says_so(self):
        # replicas:=2 on the analyzer, one replica on the simulator: it used to publish nothing,
        # log nothing and exit 0. Now one ERROR line names the replica's missing scene topic.
        sim = subprocess.Popen(["roslaunch", "granular_langevin", "vibrated_1d.launch", "analyzer:=false",
                                "duration:=1e7", "ns:=lone"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True)
        env = dict(os.environ, ROS_NAMESPACE="lone")
        ana = subprocess.Popen(["rosrun", "granular_langevin", "analyzer", "_replicas:=2"], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            time.sleep(16.0)
        finally:
            log = interrupt(ana)[0]
            interrupt(sim)
        self.assertIn("no scene on /lone/replica1/scene", log)
        self.assertIn("does the simulator run 2 replicas?", log)

    def test_live_merge_is_two_single_runs_merged_with_errors_of_twice_the_data(self):
        live = self.path("live.bag")
        fits, band2_fits = [], []
        sub = rospy.Subscriber("/analyzer/fit", LangevinFit, fits.append, queue_size=100)
        sub2 = rospy.Subscriber("/analyzer/band2_fit", LangevinFit, band2_fits.append, queue_size=100)
        r = run(["roslaunch", "granular_langevin", "vibrated_1d.launch", "real_time_factor:=0", "replicas:=2", "duration:=%g" % DURATION,
                 "record:=true", "bag:=" + live, "analysis_file:=" + self.path("analysis.json"),
                 "summary_file:=" + self.path("summary.json")])
        self.assertEqual(r.returncode, 0, r.stdout[-3000:] + r.stderr[-2000:])
        sub.unregister(), sub2.unregister()
        with open(self.path("analysis.json")) as f:
            merged = json.load(f)
        # The last LangevinFit is the final analysis, field for field (message and JSON are
        # filled from one list of estimates).
        self.assertTrue(fits, "no /analyzer/fit")
        last = fits[-1]
        self.assertEqual(last.replicas, 2)
        band1, band2 = merged["fits"][0], merged["fits"][1]
        pairs = [(k, band1[k]) for k in ("mu_hat", "omega_hat", "amplitude", "fdr_ratio", "mu_hat_fdt",
                                         "omega_hat_fdt")]
        pairs += [(k + "_err", band1[k + "_err"]) for k, _ in list(pairs)]
        for field, value in pairs:
            got = getattr(last, field)
            self.assertTrue(got == value or (value is None and math.isnan(got)), (field, got, value))
        # The second band on its own topic, published only when it has a fit.
        if band2["mu_hat"] is None:
            self.assertFalse(band2_fits and band2_fits[-1].sim_time_c_over_g == last.sim_time_c_over_g)
        else:
            self.assertTrue(band2_fits)
            self.assertEqual(band2_fits[-1].band, 2)
            for k in ("mu_hat", "mu_hat_err", "omega_hat", "omega_hat_err", "amplitude", "amplitude_err"):
                self.assertEqual(getattr(band2_fits[-1], k), band2[k], k)
        with open(self.path("summary.json")) as f:
            summary = json.load(f)
        self.assertEqual(summary["replicas"], 2)
        self.assertEqual(summary["seeds"], [1, SEED_1])
        self.assertTrue(summary["bag_complete"])
        self.assertEqual(merged["replicas"], 2)
        self.assertTrue(merged["ok"], merged.get("message"))
        self.assertEqual(merged["unreceived_samples"], 0)
        self.assertEqual(merged["com_lost_samples"], 0)
        # The same trajectories as two plain runs with the replicas' seeds: their bags, merged
        # offline, give the live merge's numbers bit for bit.
        singles = []
        for k, seed in enumerate([1, SEED_1]):
            bag = self.path("single%d.bag" % k)
            s = run(["rosrun", "granular_langevin", "simulate", SCENE, "--duration", "%g" % DURATION,
                     "--seed", str(seed), "--bag", bag, "--json"])
            self.assertEqual(s.returncode, 0, s.stderr)
            singles.append(bag)
        offline = self.analyze(*singles)
        self.assertEqual(offline["replicas"], 2)
        for key in ("samples", "E_K_err", "mu_hat", "omega_hat_err", "P_b", "zeta", "fits", "steady"):
            self.assertIn(key, merged)
        for key in offline:
            if key in merged:
                self.assertEqual(merged[key], offline[key], key)
        # Twice the data: each error bar ~1/sqrt(2) of one replica's (the first band's: one
        # replica is too short for 0.5:20 to resolve Omega from 0 in every seed).
        one = [self.analyze(b, "--band", "0.2:8") for b in singles]
        for key in ("mu_hat", "omega_hat"):
            single = math.sqrt(sum(a[key + "_err"] ** 2 for a in one) / 2)
            ratio = merged[key + "_err"] / single
            self.assertTrue(0.55 < ratio < 0.9, "%s: merged / single error %.3f, expected ~0.71" % (key, ratio))
        single = math.sqrt(sum(a["E_K_err"] ** 2 for a in one) / 2)
        self.assertTrue(0.5 < merged["E_K_err"] / single < 0.95, merged["E_K_err"] / single)

    def test_paced_replicas_reset_together_and_topics_stay_prefix_free(self):
        counts = {0: [], 1: []}
        lock = threading.Lock()

        def on(k):
            def cb(msg):
                with lock:
                    counts[k].append(msg.header.stamp.to_sec())
            return cb
        subs = [rospy.Subscriber("/telemetry/com", ComTelemetry, on(0), queue_size=1000),
                rospy.Subscriber("/replica1/telemetry/com", ComTelemetry, on(1), queue_size=1000)]
        fits = []  # no fit at rtf 10 in seconds: the progress carries the replica count
        subs.append(rospy.Subscriber("/analyzer/progress", FitProgress, lambda m: fits.append(m), queue_size=100))
        plate_fits = []
        subs.append(rospy.Subscriber("/analyzer/plate_fit", PlateFit, plate_fits.append, queue_size=100))
        status = []
        subs.append(rospy.Subscriber("/status", SimStatus, lambda m: status.append(m), queue_size=100))
        live = self.path("paced.bag")
        proc = subprocess.Popen(["roslaunch", "granular_langevin", "vibrated_1d.launch", "replicas:=2",
                                 "real_time_factor:=10", "duration:=1e6", "record:=true", "bag:=" + live,
                                 "update_seconds:=1"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            deadline = time.time() + 60
            while not status and time.time() < deadline:
                time.sleep(0.1)
            self.assertTrue(status, "no /status within 60 s")
            time.sleep(8.0)
            with lock:
                t0, t1 = counts[0][-1] if counts[0] else 0.0, counts[1][-1] if counts[1] else 0.0
            # Both replicas paced by one clock: replica 1's newest batch is as late as replica 0's.
            self.assertTrue(counts[1], "replica 1 published nothing")
            self.assertLess(abs(t0 - t1), 10 * 0.5 + 5.0, (t0, t1))
            last = status[-1]
            self.assertGreater(last.achieved_real_time_factor, 5.0)
            self.assertLess(last.achieved_real_time_factor, 15.0)
            self.assertTrue(any(f.replicas == 2 for f in fits), [f.replicas for f in fits])
            self.assertTrue(any(f.replicas == 2 for f in plate_fits), [f.replicas for f in plate_fits])
            topics = [name for name, _ in rospy.get_published_topics()]
            for a in topics:
                for b in topics:
                    self.assertFalse(a != b and b.startswith(a + "/"), "%s is a prefix of %s" % (a, b))
            self.assertIn("/replica1/telemetry/com", topics)
            self.assertIn("/replica1/scene", topics)
            rospy.wait_for_service("/simulator/reset", timeout=10)
            res = rospy.ServiceProxy("/simulator/reset", Trigger)()
            self.assertTrue(res.success, res.message)
            time.sleep(2.0)
        finally:
            for s in subs:
                s.unregister()
            interrupt(proc)
        # Every replica's bag rolled at the reset; each is whole and ends with its stream's end.
        for k in (0, 1):
            for name in ("paced_r%d.bag" % k, "paced_r%d_reset1.bag" % k):
                with rosbag.Bag(self.path(name)) as b:
                    topics = [t for t, _, _ in b.read_messages()]
                self.assertIn("/telemetry/com", topics, name)
                self.assertEqual(topics[-1], "/stream_end", name)


if __name__ == "__main__":
    rostest.rosrun("granular_langevin", "replicas", Replicas)

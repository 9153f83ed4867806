#!/usr/bin/python3
"""The analyzer over a real roscore: live (simulator -> analyzer) and replayed
(rosbag play --clock -> analyzer) results equal analyze_bag's on the same data to round-off;
analyze_bag rejects bad input with a clear message and a non-zero exit."""
import json
import math
import os
import signal
import subprocess
import tempfile
import threading
import time
import unittest

import rosbag
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from std_msgs.msg import String

from granular_langevin.msg import ComTelemetry, FitProgress, PartialFit, PlateTelemetry, SceneInfo, SimStatus, StreamEnd

SCENES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "config", "scenes")
KEYS = ["samples", "mu_hat", "mu_hat_err", "omega_hat", "omega_hat_err", "amplitude", "E_K",
        "gof_chi2_per_dof", "K_CM", "c", "sim_time_c_over_g", "zeta", "theta", "P_b", "sigma_hat", "gaps"]


def rosrun_path(tool):
    """The package's executable, for a wrapper (/usr/bin/time) that rosrun cannot be."""
    r = subprocess.run(["catkin_find", "--first-only", "--libexec", "granular_langevin", tool], stdout=subprocess.PIPE,
                       text=True, check=True)
    return r.stdout.strip()


def run(args, timeout=240):
    return subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=timeout)


class Analyzer(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="gl_analyzer_")
        cls.bag = os.path.join(cls.tmp, "fig3.bag")
        r = run(["rosrun", "granular_langevin", "simulate", os.path.join(SCENES, "vibrated_1d_fig3.yaml"),
                 "--duration", "2e5", "--bag", cls.bag, "--json"])
        assert r.returncode == 0, r.stderr
        r = run(["rosrun", "granular_langevin", "analyze_bag", cls.bag, "--json"])
        assert r.returncode == 0, r.stderr
        cls.offline = json.loads(r.stdout)

    def assert_same(self, result, reference=None):  # default: analyze_bag on the class's bag
        for k in KEYS:
            a, b = result[k], (reference or self.offline)[k]
            self.assertTrue(a == b or abs(a - b) <= 1e-12 * max(abs(a), abs(b)), "%s: %r vs %r" % (k, a, b))

    def test_offline_result_has_the_contract_keys(self):
        for k in KEYS + ["sigma_hat_P_b", "K_CM_over_E_K", "fits", "fdr_ratio"]:
            self.assertIn(k, self.offline)
        for k in ("K_CM_over_E_K", "K_CM_over_E_K_model"):  # every estimate with its error bar
            self.assertGreater(self.offline[k + "_err"], 0.0, k)
        # the periodogram's segments: FFT-friendly (whole periods times 2^a 3^b 5^c 7^d), every
        # complete one of the stream in the spectrum
        L, S = self.offline["segment_length"], self.offline["spectrum_segments"]
        self.assertEqual(self.offline["spectrum_samples"], L * S)
        self.assertGreater(S, 1)
        self.assertLess(self.offline["samples"] - L * S, L + 1)
        n = L // 8
        self.assertEqual(n * 8, L)
        for p in (2, 3, 5, 7):
            while n % p == 0:
                n //= p
        self.assertEqual(n, 1, L)
        self.assertEqual(self.offline["gaps"], 0)
        self.assertGreaterEqual(len(self.offline["fits"]), 2)
        for f in self.offline["fits"]:
            self.assertTrue(f["ok"])
            self.assertGreater(f["mu_hat_err"], 0.0)
            self.assertGreater(f["gof_chi2_per_dof"], 0.0)  # a number (the ED spectrum: >> 1)
        # the paper's ballpark for Fig. 3 (mu-hat = 2.0, Omega-hat = 1.5, sigma-hat = 1.5 at small A0 w / c)
        self.assertLess(abs(self.offline["omega_hat"] - 1.5), 0.2)
        self.assertLess(abs(self.offline["mu_hat"] - 2.0), 0.5)

    def test_live_analyzer_equals_analyze_bag(self):
        out = os.path.join(self.tmp, "live.json")
        r = run(["roslaunch", "granular_langevin", "vibrated_1d.launch", "real_time_factor:=0", "duration:=2e5",
                 "analysis_file:=" + out])
        self.assertTrue(os.path.isfile(out), r.stdout[-2000:])
        live = json.load(open(out))
        self.assert_same(live)
        # The node's own cost while the data came, split by what it did (docs/performance.md).
        u = live["analyzer_usage"]
        self.assertGreater(u["data_wall_seconds"], 0.0)
        self.assertGreaterEqual(u["analyses"], 1)  # the rolling ones before the final
        # Each part did work: the callbacks stored the telemetry, the rolling analyses ran, and
        # roscpp's threads (the process's CPU beyond the main thread's) read the sockets.
        self.assertGreater(u["ingest_cpu_seconds"], 0.0)
        self.assertGreater(u["analysis_cpu_seconds"], 0.0)
        self.assertGreater(u["receive_cpu_seconds"], 0.0)

    def test_shutdown_mid_analysis_still_analyses_every_sample(self):
        # The launch ends (simulator gone, SIGINT) while the analyzer is busy re-analysing a
        # 1e7-sample record and the last ~1e6 samples wait in its queue: the final result must
        # still cover the whole stream (it did not, 3 runs of 3, before the node drained them).
        out, sim = os.path.join(self.tmp, "busy.json"), os.path.join(self.tmp, "busy_sim.json")
        r = run(["roslaunch", "granular_langevin", "vibrated_1d.launch", "real_time_factor:=0", "duration:=4e6", "linger:=0",
                 "analysis_file:=" + out, "summary_file:=" + sim])
        self.assertTrue(os.path.isfile(out), r.stdout[-2000:])
        streamed, analysed = json.load(open(sim)), json.load(open(out))
        self.assertEqual(analysed["gaps"], 0)
        self.assertEqual(analysed["samples"], streamed["samples"])  # every sample that came

    def test_interrupted_simulator_publishes_every_sample_it_made(self):
        # Ctrl-C to the simulator alone, mid-stream: the samples it had made but not yet sent
        # (its batch, its publisher thread's pipe) still reach the analyzer, and its summary
        # counts them. With roscpp's own SIGINT handler the publishers closed first.
        self.cut_simulator("sigint", lambda node, process: process.send_signal(signal.SIGINT))

    def test_simulator_killed_by_rosnode_publishes_every_sample_it_made(self):
        # `rosnode kill` (the master's XML-RPC shutdown request) ends the stream the same way,
        # and the analyzer killed so afterwards still analyses all it got.
        self.cut_simulator("rosnode", lambda node, process: run(["rosnode", "kill", node]))

    def cut_simulator(self, name, stop):
        out, sim_file = os.path.join(self.tmp, name + ".json"), os.path.join(self.tmp, name + "_sim.json")
        quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        analyzer = subprocess.Popen(["rosrun", "granular_langevin", "analyzer", "__name:=analyzer_" + name,
                                     "_summary_file:=" + out], **quiet)
        sim = subprocess.Popen(["rosrun", "granular_langevin", "simulator", "__name:=simulator_" + name,
                                "_scene:=" + os.path.join(SCENES, "vibrated_1d_fig3.yaml"), "_duration:=4e6",
                                "_wait_for_subscribers:=1", "_linger:=0.5", "_summary_file:=" + sim_file], **quiet)
        streaming = threading.Event()
        status = rospy.Subscriber("/status", SimStatus, lambda m: m.samples >= 2000000 and streaming.set())
        try:
            self.assertTrue(streaming.wait(timeout=60), "the simulator did not stream")
            stop("/simulator_" + name, sim)
            self.assertEqual(sim.wait(timeout=30), 0)
            time.sleep(3.0)  # wall time: the analyzer's final rolling analysis (idle 1 s)
            stop("/analyzer_" + name, analyzer)
            self.assertEqual(analyzer.wait(timeout=60), 0)
        finally:
            status.unregister()
            for p in (sim, analyzer):
                if p.poll() is None:
                    p.kill()
        streamed, analysed = json.load(open(sim_file)), json.load(open(out))
        self.assertLess(streamed["samples"], 9000000)  # it was cut: the whole run is ~1.02e7
        self.assertTrue(streamed["interrupted"])
        self.assertEqual(analysed["gaps"], 0)
        self.assertEqual(analysed["samples"], streamed["samples"])  # every sample that came

    def test_default_replay_of_a_whole_default_length_bag_equals_analyze_bag_in_every_key(self):
        # The Fig. 3 scene at its own length (2e6 time units, 2.5e6 samples): replay.launch with
        # no rate plays it as fast as the analyzer takes it, and loses nothing.
        bag, out = os.path.join(self.tmp, "full.bag"), os.path.join(self.tmp, "full_replay.json")
        r = run(["rosrun", "granular_langevin", "simulate", os.path.join(SCENES, "vibrated_1d_fig3.yaml"),
                 "--bag", bag, "--json"])
        self.assertEqual(r.returncode, 0, r.stderr)
        r = run(["rosrun", "granular_langevin", "analyze_bag", bag, "--json"])
        offline = json.loads(r.stdout)
        # The analysis streams: ten times the class bag's samples take no more memory (the record
        # once held 86 bytes a sample: 200 MB more here).
        rss = {}
        for name, path in (("small", self.bag), ("full", bag)):
            r = run(["/usr/bin/time", "-f", "peak %M", rosrun_path("analyze_bag"), path, "--json"])
            self.assertEqual(r.returncode, 0, r.stderr)
            rss[name] = int(r.stderr.strip().splitlines()[-1].split()[1]) / 1024.0  # [MB]
        print("analyze_bag peak RSS: %.1f MB (2.5e5 samples), %.1f MB (%d samples)" % (rss["small"], rss["full"],
                                                                                   offline["samples"]))
        self.assertLess(rss["full"] - rss["small"], 16.0, rss)
        t0 = time.time()
        r = run(["roslaunch", "granular_langevin", "replay.launch", "bag:=" + bag, "analysis_file:=" + out])
        wall = time.time() - t0
        self.assertTrue(os.path.isfile(out), r.stdout[-2000:])
        replayed = json.load(open(out))
        print("replay of %d samples: %.1f wall s" % (offline["samples"], wall))
        self.assertLess(wall, 120.0, r.stdout[-2000:])  # not the old rate:=1000's half hour
        self.assertEqual(replayed["gaps"], 0)
        for k, v in offline.items():  # every key of the offline analysis, nested ones too
            self.assertEqual(replayed.get(k), v, k)

    def test_replayed_bag_through_the_analyzer_equals_analyze_bag(self):
        out = os.path.join(self.tmp, "replay.json")
        r = run(["roslaunch", "granular_langevin", "replay.launch", "bag:=" + self.bag, "rate:=1e5",
                 "analysis_file:=" + out])
        self.assertTrue(os.path.isfile(out), r.stdout[-2000:])
        replayed = json.load(open(out))
        self.assert_same(replayed)
        # No partial fit unless asked (test_replay_with_partial_...): no work for what nobody asked.
        self.assertNotIn("partial", replayed["fits"][0])

    def test_replay_with_partial_publishes_the_partial_fit_analyze_bag_reports(self):
        # The fit of the part of Z that E_K does not explain, live (~partial_fit and the analysis
        # file) and offline (analyze_bag --partial): the same numbers.
        # A quarter of the default segment: the cross spectra need 8 or more segments.
        segment = str(self.offline["segment_length"] // 4)
        r = run(["rosrun", "granular_langevin", "analyze_bag", self.bag, "--partial", "--segment-length", segment,
                 "--json"])
        self.assertIn(r.returncode, (0, 3), r.stderr)
        offline = json.loads(r.stdout)["fits"][0]["partial"]
        self.assertTrue(offline["ok"], offline)
        got = []
        sub = rospy.Subscriber("/analyzer/partial_fit", PartialFit, got.append)
        out = os.path.join(self.tmp, "replay_partial.json")
        r = run(["roslaunch", "granular_langevin", "replay.launch", "bag:=" + self.bag, "rate:=1e5", "partial:=true",
                 "segment_length:=" + segment, "analysis_file:=" + out])
        sub.unregister()
        self.assertTrue(os.path.isfile(out), r.stdout[-2000:])
        live = json.load(open(out))["fits"][0]["partial"]
        self.assertEqual(sorted(live), sorted(offline))
        for k, v in offline.items():
            a = live[k]
            self.assertTrue(a == v or abs(a - v) <= 1e-12 * max(abs(a), abs(v)), "%s: %r vs %r" % (k, a, v))
        self.assertTrue(got, "no ~partial_fit message")
        m = got[-1]  # the final analysis's, as the file's
        self.assertEqual((m.band, m.band_lo, m.band_hi), (1, 0.2, 8.0))
        self.assertEqual((m.segments, m.errors), (live["segments"], live["errors"]))
        for k in ("mu_hat", "mu_hat_err", "omega_hat", "omega_hat_err", "amplitude", "amplitude_err", "coherence",
                  "gof_chi2_per_dof", "gof_p_value"):
            self.assertTrue(math.isclose(getattr(m, k), live[k], rel_tol=1e-12), "%s: %r vs %r" % (k, getattr(m, k), live[k]))

    def test_two_producers_on_one_topic_set_are_refused_loudly(self):
        # Two simulators (or a replay beside a live run) on one topic set interleave two streams'
        # indices; that mix was analysed as one record (ok, mu-hat from 3 % of the samples).
        out = os.path.join(self.tmp, "two.json")
        env = dict(os.environ, ROS_NAMESPACE="two")
        node = subprocess.Popen(["rosrun", "granular_langevin", "analyzer", "_summary_file:=" + out],
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        other = subprocess.Popen(["rostopic", "pub", "-l", "/two/telemetry/com", "granular_langevin/ComTelemetry",
                                  "{first_sample: 0}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            scene_pub = rospy.Publisher("/two/scene", SceneInfo, queue_size=10, latch=True)
            com_pub = rospy.Publisher("/two/telemetry/com", ComTelemetry, queue_size=100)
            plate_pub = rospy.Publisher("/two/telemetry/plate", PlateTelemetry, queue_size=100)
            deadline = time.time() + 30
            while time.time() < deadline and (com_pub.get_num_connections() == 0 or plate_pub.get_num_connections() == 0):
                time.sleep(0.1)
            time.sleep(2.0)  # the other publisher's connection too
            with rosbag.Bag(self.bag) as b:
                for topic, m, _ in b.read_messages(topics=["/scene", "/telemetry/com", "/telemetry/plate"]):
                    {"/scene": scene_pub, "/telemetry/com": com_pub, "/telemetry/plate": plate_pub}[topic].publish(m)
                    time.sleep(0.02)
            time.sleep(3.0)
        finally:
            node.send_signal(signal.SIGINT)
            log = node.communicate(timeout=60)[0]
            other.send_signal(signal.SIGINT)
            other.wait(timeout=30)
        result = json.load(open(out))
        self.assertTrue(result["refused"], log[-2000:])
        self.assertFalse(result["ok"])
        self.assertIn("2 publishers on /two/telemetry/com", result["message"])
        self.assertIn("two streams would mix", log)

    def test_bad_messages_from_any_node_are_counted_not_fatal(self):
        # One bad message used to abort the live analyzer (SIGABRT): a scene whose YAML has a
        # sequence as a key, a NaN sample_interval (vector::reserve), a t_first of NaN or 1e20
        # (ROS time out of range). Each is now rejected and counted, and the good stream that
        # follows is analysed exactly as analyze_bag analyses it.
        out = os.path.join(self.tmp, "robust.json")
        rejected = []  # what its /diagnostics said
        def on_diagnostics(msg):
            for st in msg.status:
                values = {kv.key: kv.value for kv in st.values}
                if "rejected_messages" in values and "robust" in st.name:
                    rejected.append((st.level, int(values["rejected_messages"])))
        diagnostics = rospy.Subscriber("/diagnostics", DiagnosticArray, on_diagnostics)
        analysed = set()  # record lengths the analyzer's analyses reported
        progress = rospy.Subscriber("/robust/analyzer/progress", FitProgress, lambda m: analysed.add(m.samples))
        status_pub = rospy.Publisher("/robust/status", SimStatus, queue_size=10)
        end_pub = rospy.Publisher("/robust/stream_end", StreamEnd, queue_size=10)
        env = dict(os.environ, ROS_NAMESPACE="robust")
        node = subprocess.Popen(["rosrun", "granular_langevin", "analyzer", "_summary_file:=" + out],
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            pubs = {"/scene": rospy.Publisher("/robust/scene", SceneInfo, queue_size=10, latch=True),
                    "/telemetry/com": rospy.Publisher("/robust/telemetry/com", ComTelemetry, queue_size=100),
                    "/telemetry/plate": rospy.Publisher("/robust/telemetry/plate", PlateTelemetry, queue_size=100)}
            deadline = time.time() + 30
            while time.time() < deadline and any(p.get_num_connections() == 0 for p in pubs.values()):
                time.sleep(0.1)
            with rosbag.Bag(self.bag) as b:
                messages = [(t, m) for t, m, _ in b.read_messages(topics=list(pubs))]
            scene = next(m for t, m in messages if t == "/scene")
            bad = [("/scene", SceneInfo(yaml="? [1, 2]\n: 3\n", sample_interval=1.0)),
                   ("/scene", SceneInfo(yaml=scene.yaml, dimension=1, N=100, sample_interval=float("nan")))]
            good_com = next(m for t, m in messages if t == "/telemetry/com")
            for field, value in (("t_first", float("nan")), ("t_first", 1e20), ("first_sample", 2 ** 60),
                                 ("sample_interval", float("nan"))):
                m = ComTelemetry(first_sample=good_com.first_sample, t_first=good_com.t_first,
                                 sample_interval=good_com.sample_interval, Z=good_com.Z[:100],
                                 V_z=good_com.V_z[:100], E_K=good_com.E_K[:100])
                setattr(m, field, value)
                bad.append(("/telemetry/com", m))
            deadline = time.time() + 10
            while time.time() < deadline and (status_pub.get_num_connections() == 0 or
                                               end_pub.get_num_connections() == 0):
                time.sleep(0.1)
            for topic, m in bad[:2]:
                pubs[topic].publish(m)
                time.sleep(0.3)
            # Batches before the scene are held and judged when it comes: a t_first of 1e20 is
            # wrong only for the scene's times. The others come after it.
            for topic, m in bad[3:5]:
                pubs[topic].publish(m)
                time.sleep(0.1)
            # A status that claims more samples than the scene's whole stream, before or after
            # the scene (the order of two topics is not kept): rejected either way.
            status_pub.publish(SimStatus(samples=10 ** 15))
            time.sleep(0.3)
            pubs["/scene"].publish(scene)
            time.sleep(0.5)
            for topic, m in bad[2:3] + bad[5:]:
                pubs[topic].publish(m)
                time.sleep(0.1)
            bad.append(("/status", None))
            # An end that says "collapsed after 1 sample", before the samples and after them:
            # rejected when the stream outgrows it, and at once.
            end_pub.publish(StreamEnd(stop_reason="collapse", collapsed=True, samples=1))
            time.sleep(0.3)
            for topic, m in messages:
                if topic != "/scene":
                    pubs[topic].publish(m)
                    time.sleep(0.05)
            # The last end after the last analysis: no analysis follows it, yet the diagnostics
            # (on wall time, whatever /clock does) and the summary at shutdown must count it.
            total = sum(len(m.Z) for t, m in messages if t == "/telemetry/com")
            deadline = time.time() + 30
            while time.time() < deadline and total not in analysed:
                time.sleep(0.1)
            self.assertIn(total, analysed)
            time.sleep(0.5)
            end_pub.publish(StreamEnd(stop_reason="collapse", collapsed=True, samples=1))
            bad += [("/stream_end", None)] * 2
            deadline = time.time() + 20
            while time.time() < deadline and not any(n >= len(bad) for _, n in rejected):
                time.sleep(0.2)
            alive = node.poll() is None
        finally:
            node.send_signal(signal.SIGINT)
            log = node.communicate(timeout=60)[0]
        self.assertTrue(alive, "the analyzer died: " + log[-2000:])
        self.assertEqual(node.returncode, 0, log[-2000:])
        diagnostics.unregister()
        progress.unregister()
        result = json.load(open(out))
        self.assertEqual(result["rejected_messages"], len(bad), log[-3000:])
        self.assertLess(result["produced_samples"], 10 ** 15)
        self.assertFalse(result["refused"])
        self.assert_same(result)
        self.assertIn((DiagnosticStatus.WARN, len(bad)), rejected)

    def test_a_stalled_analyzer_counts_every_sample_once(self):
        # SIGSTOP mid-stream until the simulator has made more than its publisher queues hold
        # (4e6 samples) twice over, at least 8 s: they overflow and drop batches, and the
        # stream may end before the analyzer wakes. It used to end with 72 % of the samples
        # missing and "gaps 0, lost_samples 0", or a lost count 13 times the whole stream.
        made = [0]
        status = rospy.Subscriber("/status", SimStatus, lambda m: made.__setitem__(0, m.samples))
        out, sim = os.path.join(self.tmp, "stalled.json"), os.path.join(self.tmp, "stalled_sim.json")
        launch = subprocess.Popen(["roslaunch", "granular_langevin", "vibrated_1d.launch", "real_time_factor:=0", "duration:=1.2e7",
                                   "analysis_file:=" + out, "summary_file:=" + sim],
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            pid = None
            deadline = time.time() + 60
            while pid is None and time.time() < deadline:  # the analyzer, once it receives
                r = run(["pgrep", "-f", "granular_langevin/analyzer.*__name:=analyzer"])
                pids = r.stdout.split()
                if pids and run(["rostopic", "list"]).stdout.count("/analyzer/fit"):
                    pid = int(pids[0])
                time.sleep(0.2)
            self.assertIsNotNone(pid)
            time.sleep(1.0)
            os.kill(pid, signal.SIGSTOP)
            at_stop, stopped = made[0], time.time()
            time.sleep(8.0)
            while made[0] < at_stop + 8000000 and time.time() < stopped + 60:  # a slow machine
                time.sleep(0.2)
            os.kill(pid, signal.SIGCONT)
        finally:
            log = launch.communicate(timeout=300)[0]
            status.unregister()
        streamed, analysed = json.load(open(sim)), json.load(open(out))
        produced = streamed["samples"]
        self.assertEqual(analysed["produced_samples"], produced, log[-2000:])
        self.assertEqual(analysed["com_received_samples"] + analysed["com_lost_samples"] +
                         analysed["unreceived_samples"], produced)
        self.assertLess(analysed["com_received_samples"], produced)  # the stall did drop some
        self.assertLessEqual(analysed["lost_samples"], produced)
        self.assertGreaterEqual(analysed["lost_samples"], analysed["com_lost_samples"])

    def test_analyze_bag_rejects_bad_input(self):
        def bag_with(name, writes):
            path = os.path.join(self.tmp, name)
            with rosbag.Bag(path, "w") as b:
                for topic, msg in writes:
                    b.write(topic, msg, rospy.Time(1))
            return path

        with rosbag.Bag(self.bag) as b:
            scene = next(m for _, m, _ in b.read_messages(topics=["/scene"]))
        com = ComTelemetry(first_sample=0, t_first=0.0, sample_interval=0.1, Z=[1.0] * 100,
                           V_z=[0.0] * 100, E_K=[1.0] * 100)
        bad = ComTelemetry(first_sample=0, t_first=0.0, sample_interval=0.1, Z=[1.0, float("nan")],
                           V_z=[0.0, 0.0], E_K=[1.0, 1.0])
        cases = [(bag_with("empty.bag", []), "no /telemetry/com"),
                 (bag_with("status_only.bag", [("/status", String(data="x"))]), "no /telemetry/com"),
                 (bag_with("wrong_type.bag", [("/scene", scene), ("/telemetry/com", String(data="x"))]),
                  "std_msgs/String"),
                 (bag_with("nan.bag", [("/scene", scene), ("/telemetry/com", bad)]), "not finite"),
                 (bag_with("no_scene.bag", [("/telemetry/com", com)]), "scene"),
                 (os.path.join(self.tmp, "missing.bag"), "cannot read")]
        for path, words in cases:
            r = run(["rosrun", "granular_langevin", "analyze_bag", path, "--json"])
            self.assertEqual(r.returncode, 2, path + ": " + r.stderr)
            self.assertIn(words, r.stderr, path)
        # An edited scene (mass 1 -> 2 rescales mu-hat by 0.7 without a sample changing) fails
        # the scene's checksum: refused, not analysed.
        edited = os.path.join(self.tmp, "edited_scene.bag")
        with rosbag.Bag(self.bag) as src, rosbag.Bag(edited, "w") as dst:
            for topic, msg, t in src.read_messages():
                if topic == "/scene":
                    self.assertIn("mass: 1\n", msg.yaml)
                    msg.yaml = msg.yaml.replace("mass: 1\n", "mass: 2\n")
                dst.write(topic, msg, t)
        r = run(["rosrun", "granular_langevin", "analyze_bag", edited, "--json"])
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("the scene does not match its checksum", r.stderr)
        # An end that counts fewer samples than the bag holds (and says collapsed) is not its end.
        lying_end = os.path.join(self.tmp, "lying_end.bag")
        with rosbag.Bag(self.bag) as src, rosbag.Bag(lying_end, "w") as dst:
            for topic, msg, t in src.read_messages():
                if topic == "/stream_end":
                    msg.samples, msg.collapsed = 5, True
                dst.write(topic, msg, t)
        r = run(["rosrun", "granular_langevin", "analyze_bag", lying_end, "--json"])
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("the stream's end counts 5 samples, fewer than the bag's", r.stderr)
        # A replica bag of another scene is refused by its name, whatever came before it.
        other_scene, other = os.path.join(self.tmp, "n50.yaml"), os.path.join(self.tmp, "n50.bag")
        with open(os.path.join(SCENES, "vibrated_1d_fig3.yaml")) as f:
            text = f.read().replace("N: 100", "N: 50").replace("seed: 1", "seed: 2")
        with open(other_scene, "w") as f:
            f.write(text)
        r = run(["rosrun", "granular_langevin", "simulate", other_scene, "--duration", "2e4", "--bag", other, "--json"])
        self.assertEqual(r.returncode, 0, r.stderr)
        r = run(["rosrun", "granular_langevin", "analyze_bag", self.bag, other, "--json"])
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn(other + ": not a replica of " + self.bag, r.stderr)
        r = run(["rosrun", "granular_langevin", "analyze_bag", self.bag, "--band", "5000:6000"])
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("band 5000:6000", r.stderr)
        r = run(["rosrun", "granular_langevin", "analyze_bag", self.bag, "--band", "8:2"])
        self.assertEqual(r.returncode, 2)
        self.assertIn("8:2", r.stderr)


if __name__ == "__main__":
    rospy.init_node("test_analyzer")
    rostest.rosrun("granular_langevin", "analyzer", Analyzer)

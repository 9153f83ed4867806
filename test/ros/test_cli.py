#!/usr/bin/python3
"""Determinism and failure behaviour through the real commands: a roslaunch with record:=true
yields the same telemetry, sample for sample, as `simulate --bag`; Ctrl-C leaves readable bags
that hold every sample made;
bad parameters make the node exit non-zero naming the key."""
import json
import os
import signal
import subprocess
import tempfile
import time
import unittest

import rosbag
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import yaml
import rospy
import rostest

TOPICS = ["/telemetry/com", "/telemetry/plate", "/telemetry/horizontal"]
FIELDS = {"/telemetry/com": ["Z", "V_z", "E_K"], "/telemetry/plate": ["phase", "work"],
          "/telemetry/horizontal": ["E_K_x"]}


def read_samples(path):
    """Every channel of a bag's telemetry as flat lists, checking that indices are contiguous."""
    out = {}
    with rosbag.Bag(path) as bag:
        nxt = {}
        for topic, msg, _ in bag.read_messages(topics=TOPICS):
            first = msg.first_sample
            assert first == nxt.get(topic, 0), "%s: gap before sample %d" % (topic, first)
            for f in FIELDS[topic]:
                out.setdefault(topic + "/" + f, []).extend(getattr(msg, f))
            nxt[topic] = first + len(getattr(msg, FIELDS[topic][0]))
    return out


def scene(name):
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "config", "scenes", name)


class Cli(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="gl_cli_")

    def launch_recorded(self, launch, duration, bag):
        return subprocess.run(["roslaunch", "granular_langevin", launch, "real_time_factor:=0", "duration:=%g" % duration,
                               "record:=true", "bag:=" + bag], stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, timeout=240, text=True)

    def simulate_bag(self, scene_file, duration, bag, *extra):
        r = subprocess.run(["rosrun", "granular_langevin", "simulate", scene_file, "--duration",
                            "%g" % duration, "--bag", bag, "--json"] + list(extra), stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, timeout=240, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        return json.loads(r.stdout)

    def check_same(self, launch, scene_file, duration, channels):
        live, direct = os.path.join(self.tmp, "live.bag"), os.path.join(self.tmp, "direct.bag")
        r = self.launch_recorded(launch, duration, live)
        self.assertTrue(os.path.isfile(live), r.stdout[-3000:])
        summary = self.simulate_bag(scene_file, duration, direct)
        a, b = read_samples(live), read_samples(direct)
        self.assertEqual(sorted(a), sorted(channels))
        self.assertEqual(sorted(a), sorted(b))
        for key in a:
            self.assertEqual(len(a[key]), summary["samples"], key)
            self.assertEqual(a[key], b[key], key)  # bit for bit

    def test_replicas_are_the_same_trajectories_whatever_the_threads(self):
        def run(*args):
            r = subprocess.run(["rosrun", "granular_langevin", "simulate", scene("vibrated_1d_fig3.yaml"),
                                "--duration", "2e4", "--json"] + list(args), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, timeout=240, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            return json.loads(r.stdout)

        one, two = run("--replicas", "3", "--threads", "1"), run("--replicas", "3", "--threads", "2")
        self.assertEqual(one["replicas"], 3)
        self.assertEqual(one["seeds"], two["seeds"])
        self.assertEqual(one["seeds"][0], 1)  # replica 0 is the scene's own seed: the plain run
        plain = run()
        for a, b in zip(one["replica_summaries"], two["replica_summaries"]):
            for key in ("E_K", "E_K_err", "Z_mean", "zeta", "P_b", "events"):
                self.assertEqual(a[key], b[key], key)  # bit for bit
        self.assertEqual(one["replica_summaries"][0]["E_K"], plain["E_K"])
        # The merged estimate is the replicas' mean, its error that of the mean.
        values = [p["E_K"] for p in one["replica_summaries"]]
        errors = [p["E_K_err"] for p in one["replica_summaries"]]
        self.assertAlmostEqual(one["E_K"], sum(values) / 3, delta=1e-9 * one["E_K"])
        self.assertAlmostEqual(one["E_K_err"], sum(e * e for e in errors) ** 0.5 / 3, delta=1e-9 * one["E_K_err"])
        self.assertEqual(one["events"], sum(p["events"] for p in one["replica_summaries"]))
        # Values without an error are merged too, not replica 0's: c (and the drive's omega-hat,
        # scaled by it) the mean, the audit's worst, the closest approach the smallest.
        parts = one["replica_summaries"]
        self.assertNotEqual(parts[0]["c"], parts[1]["c"])
        self.assertAlmostEqual(one["c"], sum(p["c"] for p in parts) / 3, delta=1e-12 * one["c"])
        self.assertAlmostEqual(one["drive_omega_hat"], sum(p["drive_omega_hat"] for p in parts) / 3, delta=1e-12 * one["c"])
        self.assertEqual(one["min_separation"], min(p["min_separation"] for p in parts))
        self.assertEqual(abs(one["energy_residual"]), max(abs(p["energy_residual"]) for p in parts))
        self.assertEqual(one["N"], 100)

    def test_replica_bags_analyse_as_analyze_bag_does(self):
        bag = os.path.join(self.tmp, "rep.bag")
        r = subprocess.run(["rosrun", "granular_langevin", "simulate", scene("vibrated_1d_fig3.yaml"),
                            "--duration", "2e5", "--replicas", "2", "--bag", bag, "--json"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=240, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        merged = json.loads(r.stdout)
        paths = [os.path.join(self.tmp, "rep_r0.bag"), os.path.join(self.tmp, "rep_r1.bag")]
        self.assertEqual(merged["bags"], paths)
        a = subprocess.run(["rosrun", "granular_langevin", "analyze_bag"] + paths + ["--json"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=240, text=True)
        self.assertEqual(a.returncode, 0, a.stderr)
        self.assertEqual(merged["analysis"], json.loads(a.stdout))  # bit for bit
        self.assertEqual(merged["analysis"]["replicas"], 2)

    def test_recorded_launch_equals_simulate_bag_1d_plate(self):
        self.check_same("vibrated_1d.launch", scene("vibrated_1d_fig3.yaml"), 2e4,
                        ["/telemetry/com/Z", "/telemetry/com/V_z", "/telemetry/com/E_K",
                         "/telemetry/plate/phase", "/telemetry/plate/work"])

    def test_recorded_launch_equals_simulate_bag_2d_thermal(self):
        self.check_same("thermal_2d.launch", scene("thermal_2d_fig6.yaml"), 2e3,
                        ["/telemetry/com/Z", "/telemetry/com/V_z", "/telemetry/com/E_K",
                         "/telemetry/horizontal/E_K_x"])

    def test_ctrl_c_leaves_readable_bags(self):
        direct = os.path.join(self.tmp, "interrupted.bag")
        p = subprocess.Popen(["rosrun", "granular_langevin", "simulate", scene("vibrated_1d_fig3.yaml"),
                              "--duration", "1e7", "--bag", direct, "--json"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(3.0)
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
        self.assertEqual(p.returncode, 0, err)
        self.assertTrue(json.loads(out)["interrupted"])
        self.assertGreater(len(read_samples(direct)["/telemetry/com/Z"]), 1000)

        # roslaunch sends SIGINT to every node at once. The bag must still hold every sample the
        # simulator made (its summary's count): a rosbag record beside the simulator missed the
        # last batches. At full speed, so that batches are in flight when the signal comes.
        live = os.path.join(self.tmp, "live_interrupted.bag")
        summary = os.path.join(self.tmp, "interrupted_summary.json")
        p = subprocess.Popen(["roslaunch", "granular_langevin", "vibrated_1d.launch", "real_time_factor:=0", "duration:=3e7",
                              "record:=true", "bag:=" + live, "summary_file:=" + summary],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(8.0)
        p.send_signal(signal.SIGINT)
        p.wait(timeout=60)
        self.assertTrue(os.path.isfile(live), os.listdir(self.tmp))  # closed, not .active
        made = json.load(open(summary))
        self.assertTrue(made["interrupted"])
        self.assertTrue(made["bag_complete"])
        self.assertGreater(made["samples"], 1000)
        self.assertEqual(len(read_samples(live)["/telemetry/com/Z"]), made["samples"])

    def test_one_parameter_list_the_readme_the_launch_files_and_the_nodes_agree_on(self):
        # The README's `name (type, default, range)` bullets, the nodes' own parameter names
        # (read from their sources) and the launch files' args: one list. Every arg has a doc
        # and a default, so that roslaunch --ros-args lists none as required.
        import re
        import xml.etree.ElementTree as ET
        root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
        readme = open(os.path.join(root, "README.md")).read()
        def bullets(section):
            text = readme.split("### " + section, 1)[1].split("\n### ", 1)[0].split("\n## ", 1)[0]
            return set(re.findall(r"^- `(\w+)` \(", text, re.M))
        sim_src = open(os.path.join(root, "src", "nodes", "simulator_node.cpp")).read()
        keys = set(re.findall(r'"(\w+)"', sim_src.split("kNodeKeys = {", 1)[1].split("};", 1)[0]))
        self.assertEqual(bullets("simulator"), (keys | {"scene"}) - {"knobs", "diagnostic_period"})
        ana_src = open(os.path.join(root, "src", "nodes", "analyzer_node.cpp")).read()
        ana = set(re.findall(r'_param\(pnh_?, "(\w+)"', ana_src)) | set(re.findall(r'getParam\("(\w+)"', ana_src))
        self.assertEqual(bullets("analyzer"), ana)
        def args(name):
            tree = ET.parse(os.path.join(root, "launch", name))
            return {a.get("name"): a for a in tree.getroot().iter("arg") if a.get("value") is None}
        for launch in ("vibrated_1d.launch", "thermal_2d.launch", "vibrated_2d_lab.launch", "replay.launch",
                       "analyzer.launch"):
            for name, a in args(launch).items():
                self.assertIsNotNone(a.get("doc"), "%s: arg %s has no doc" % (launch, name))
                if launch != "replay.launch" or name != "bag":  # the one a replay cannot do without
                    # Not empty either: roslaunch --ros-args lists an empty default as required.
                    self.assertTrue(a.get("default"), "%s: arg %s has no default" % (launch, name))
        launch_args = set(args("vibrated_1d.launch"))
        self.assertLessEqual(bullets("simulator") - {"wait_for_subscribers"}, launch_args)
        self.assertLessEqual({"analysis_file" if k == "summary_file" else k for k in bullets("analyzer")}, launch_args)
        self.assertEqual(set(args("vibrated_1d.launch")), set(args("thermal_2d.launch")))

    def test_scene_launch_files_pass_simulation_launch_arguments_on(self):
        # vibrated_1d.launch and thermal_2d.launch include simulation.launch with pass_all_args:
        # its node parameters must reach the nodes through them (dumped, no master needed).
        for launch in ("vibrated_1d.launch", "thermal_2d.launch"):
            r = subprocess.run(["roslaunch", "--dump-params", "granular_langevin", launch,
                                "samples_per_message:=1024", "max_duty:=0.5", "seed:=7", "duration:=5"],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=60, text=True)
            self.assertEqual(r.returncode, 0, r.stdout)
            params = yaml.safe_load(r.stdout)
            self.assertEqual(params["/simulator/samples_per_message"], 1024, launch)
            self.assertEqual(params["/simulator/seed"], 7, launch)
            self.assertEqual(params["/simulator/duration"], 5.0, launch)
            self.assertEqual(params["/analyzer/max_duty"], 0.5, launch)
            self.assertTrue(params["/use_sim_time"], launch)

    def test_a_launch_does_not_inherit_the_last_launchs_parameters(self):
        # roslaunch leaves node parameters on the master; the nodes clear their own first
        # (clear_params), so a seed or a window set once does not hold for the next launch.
        for extra in (["seed:=7", "window:=100000"], []):
            r = subprocess.run(["roslaunch", "granular_langevin", "vibrated_1d.launch", "real_time_factor:=0", "duration:=5",
                                "linger:=0"] + extra,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=120, text=True)
            self.assertEqual(r.returncode, 0, r.stdout[-2000:])
        self.assertFalse(rospy.has_param("/simulator/seed"))
        self.assertEqual(rospy.get_param("/analyzer/window"), 262144)
        self.assertEqual(rospy.get_param("/simulator/duration"), 5.0)

    def test_a_scene_without_warmup_records_from_t_0(self):
        # Its first messages are stamped t = 0, below rosbag's TIME_MIN: `simulate --bag` used to
        # fail ("Tried to insert a message with time less than ros::TIME_MIN").
        with open(scene("vibrated_1d_fig3.yaml")) as f:
            s = yaml.safe_load(f)
        s["warmup"] = 0.0
        path, bag = os.path.join(self.tmp, "w0.yaml"), os.path.join(self.tmp, "w0.bag")
        with open(path, "w") as f:
            yaml.safe_dump(s, f)
        summary = self.simulate_bag(path, 2000, bag)
        samples = read_samples(bag)  # contiguous from index 0
        self.assertEqual(len(samples["/telemetry/com/Z"]), summary["samples"])
        with rosbag.Bag(bag) as b:
            first = next(b.read_messages(topics=["/scene"]))
        self.assertEqual(first.message.header.stamp.to_sec(), 0.0)  # the stamp keeps sim time
        self.assertEqual(first.timestamp.to_nsec(), 1)  # the bag's time: ros::TIME_MIN
        r = subprocess.run(["rosrun", "granular_langevin", "analyze_bag", bag, "--json"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=120, text=True)
        # Without a warm-up the 2000 time units are the gas settling from its start: analysed, and
        # said to be no steady state (so its fits are not what the model describes).
        analysis = json.loads(r.stdout)
        self.assertIs(analysis["steady"], False)
        self.assertIn("not a steady state", r.stderr)
        self.assertIn("(this run's is 0)", r.stderr)
        self.assertIn(r.returncode, (0, 3), r.stderr)  # 3: a band's fit failed on the transient
        self.assertEqual(analysis["samples"], summary["samples"])  # every sample, in the moments

    def test_bag_of_a_run_stopped_before_its_first_sample_says_so(self):
        # Gamma = 1e6 launches rods beyond the resolved height at t = 0 (resolution_lost).
        path, bag = os.path.join(self.tmp, "g6.yaml"), os.path.join(self.tmp, "g6.bag")
        with open(path, "w") as f:
            f.write("dimension: 1\nN: 100\nrestitution: 0.99\nduration: 100\n"
                    "boundary: {type: vibrating_plate, Gamma: 1e6, omega: 1}\n")
        r = subprocess.run(["rosrun", "granular_langevin", "simulate", path, "--bag", bag, "--json"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=60, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("resolution_lost", r.stderr)
        self.assertEqual(json.loads(r.stdout)["stop_reason"], "resolution_lost")
        r = subprocess.run(["rosrun", "granular_langevin", "analyze_bag", bag],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=60, text=True)
        self.assertEqual(r.returncode, 2)
        self.assertIn("stopped before its first sample", r.stderr)
        # Launched with the analyzer, both summary files say what happened (the analyzer's used
        # to be missing: it only wrote one after an analysis of >= 64 samples).
        sim, ana = os.path.join(self.tmp, "g6_sim.json"), os.path.join(self.tmp, "g6_analysis.json")
        r = subprocess.run(["roslaunch", "granular_langevin", "vibrated_1d.launch", "real_time_factor:=0", "scene:=" + path,
                            "summary_file:=" + sim, "analysis_file:=" + ana], stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, timeout=120, text=True)
        self.assertTrue(os.path.isfile(ana), r.stdout[-3000:])
        with open(sim) as f:
            self.assertEqual(json.load(f)["stop_reason"], "resolution_lost")
        with open(ana) as f:
            a = json.load(f)
        self.assertFalse(a["ok"])
        self.assertEqual(a["samples"], 0)
        self.assertIn("fewer than 64 samples", a["message"])

    def test_a_jammed_bed_says_so_when_streamed(self):
        # A bed on a static floor with the TC model jams (gtest GrindingCollapse.AJammedBedIsNamedAsSuch):
        # simulate --bag and the simulator node say so, as simulate's batch run does.
        path = os.path.join(self.tmp, "jam.yaml")
        with open(path, "w") as f:
            f.write("dimension: 2\nN: 1000\nL_hat: 10\nrestitution: 0.9\ntc: 1.0e-4\nseed: 1\n"
                    "initial_temperature: 10\nwarmup: 0\nduration: 50\nmax_events: 5000000\n"
                    "boundary: {type: floor}\n")
        for args in ([], ["--bag", os.path.join(self.tmp, "jam.bag")]):
            r = subprocess.run(["rosrun", "granular_langevin", "simulate", path, "--json"] + args,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=120, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("simulate: nearly jammed: lately", r.stderr, args)
            self.assertIn("a larger tc than 0.0001", r.stderr, args)
            j = json.loads(r.stdout)
            self.assertEqual(j["stop_reason"], "max_events")
            self.assertGreater(j["events_per_free_time"], 1e3)
        statuses = []  # the node's /diagnostics while it runs, and its last one at the end
        sub = rospy.Subscriber("/diagnostics", DiagnosticArray,
                               lambda m: statuses.extend(st for st in m.status if "simulator" in st.name))
        r = subprocess.run(["roslaunch", "granular_langevin", "thermal_2d.launch", "real_time_factor:=0", "scene:=" + path,
                            "analyzer:=false", "linger:=1.0"], stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, timeout=120, text=True)
        sub.unregister()
        self.assertIn("simulator: nearly jammed: lately", r.stdout, r.stdout[-3000:])
        jammed = [st for st in statuses if st.message == "nearly jammed: crawling (see tc)"]
        self.assertTrue(jammed, [(st.level, st.message) for st in statuses])
        self.assertEqual(jammed[-1].level, DiagnosticStatus.WARN)
        rate = {kv.key: kv.value for kv in jammed[-1].values}["events_per_free_time"]
        self.assertGreater(float(rate), 1e3)

    def reindexed_samples(self, bag):
        """Samples analyze_bag reads from a bag its writer could not close, after rosbag reindex."""
        r = subprocess.run(["rosbag", "reindex", bag], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           timeout=120, text=True)
        self.assertEqual(r.returncode, 0, r.stdout)
        r = subprocess.run(["rosrun", "granular_langevin", "analyze_bag", bag, "--json"], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, timeout=120, text=True)
        self.assertIn(r.returncode, (0, 3), r.stderr)
        self.assertEqual(json.loads(r.stdout)["gaps"], 0)
        return len(read_samples(bag)["/telemetry/com/Z"])  # contiguous from 0 (read_samples checks)

    def analyze(self, bag):
        r = subprocess.run(["rosrun", "granular_langevin", "analyze_bag", bag, "--json"], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, timeout=120, text=True)
        self.assertIn(r.returncode, (0, 3), r.stderr)  # 3: a band's fit failed, the analysis stands
        return json.loads(r.stdout), r.stderr

    def test_a_killed_recording_analyses_from_its_verified_batches(self):
        # kill -9 leaves the last batch without its checksum after rosbag reindex: the batches
        # before it analyse, the tail is counted as unverified_samples and left out. First the
        # exact shape (a copy without the last checksum), then real kills at seeded moments.
        bag = os.path.join(self.tmp, "whole.bag")
        self.simulate_bag(scene("vibrated_1d_fig3.yaml"), 2e4, bag, "--samples-per-message", "4096")
        cut, shorter = os.path.join(self.tmp, "cut.bag"), os.path.join(self.tmp, "shorter.bag")
        with rosbag.Bag(bag) as src:
            msgs = list(src.read_messages())
        last = max(m.first_sample for t, m, _ in msgs if t == "/telemetry/com")
        tail = [m for t, m, _ in msgs if t == "/telemetry/com" and m.first_sample == last][0]
        with rosbag.Bag(cut, "w") as a, rosbag.Bag(shorter, "w") as b:
            for t, m, stamp in msgs:
                is_last = getattr(m, "first_sample", None) == last
                if not (t == "/telemetry/checksum" and is_last):
                    a.write(t, m, stamp)
                if not (is_last and t.startswith("/telemetry/")):
                    b.write(t, m, stamp)
        got, err = self.analyze(cut)
        self.assertEqual(got["unverified_samples"], len(tail.Z))
        self.assertIn("left out", err)
        reference, _ = self.analyze(shorter)  # the same bag without that batch at all
        self.assertEqual(reference["unverified_samples"], 0)
        for k, v in reference.items():
            if k != "unverified_samples":
                self.assertEqual(got[k], v, k)
        # A checksum missing before the last one is damage, named, and refused.
        middle = sorted(m.first_sample for t, m, _ in msgs if t == "/telemetry/checksum")[1]
        holed = os.path.join(self.tmp, "holed.bag")
        with rosbag.Bag(holed, "w") as a:
            for t, m, stamp in msgs:
                if not (t == "/telemetry/checksum" and m.first_sample == middle):
                    a.write(t, m, stamp)
        r = subprocess.run(["rosrun", "granular_langevin", "analyze_bag", holed, "--json"], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, timeout=120, text=True)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("no checksum for a batch at first_sample %d" % middle, r.stderr)
        import random
        rng = random.Random(35)
        for k in range(3):
            killed = os.path.join(self.tmp, "killed%d.bag" % k)
            p = subprocess.Popen(["rosrun", "granular_langevin", "simulate", scene("vibrated_1d_fig3.yaml"),
                                  "--duration", "1e7", "--samples-per-message", "4096", "--bag", killed],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            time.sleep(1.5 + 3.0 * rng.random())
            subprocess.run(["pkill", "-9", "-f", "simulate .*killed%d.bag" % k])
            p.wait(timeout=30)
            r = subprocess.run(["rosbag", "reindex", killed], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               timeout=120, text=True)
            self.assertEqual(r.returncode, 0, r.stdout)
            got, err = self.analyze(killed)
            self.assertEqual(got["gaps"], 0)
            self.assertGreater(got["samples"], 0)
            self.assertNotIn("damaged", err)

    def test_a_namespaced_recording_analyses(self):
        # ns:=NAME record:=true: every topic of the bag under /NAME; analyze_bag finds the one
        # suite ("no /telemetry/com messages" before), and refuses a bag holding two.
        bag = os.path.join(self.tmp, "ns.bag")
        r = subprocess.run(["roslaunch", "granular_langevin", "vibrated_1d.launch", "real_time_factor:=0", "ns:=suite1",
                            "duration:=2e4", "record:=true", "bag:=" + bag], stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, timeout=240, text=True)
        self.assertEqual(r.returncode, 0, r.stdout[-2000:])
        got, _ = self.analyze(bag)
        plain = os.path.join(self.tmp, "plain.bag")
        self.simulate_bag(scene("vibrated_1d_fig3.yaml"), 2e4, plain)
        reference, _ = self.analyze(plain)  # the same scene and seed, on the plain topics
        for k in ("samples", "E_K", "Z_mean", "mu_hat", "zeta"):
            self.assertEqual(got[k], reference[k], k)
        two = os.path.join(self.tmp, "two.bag")
        with rosbag.Bag(bag) as a, rosbag.Bag(two, "w") as b:
            for t, m, stamp in a.read_messages():
                b.write(t, m, stamp)
                b.write(t.replace("/suite1/", "/suite2/"), m, stamp)
        r = subprocess.run(["rosrun", "granular_langevin", "analyze_bag", two], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, timeout=120, text=True)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("several suites (/suite1/ /suite2/)", r.stderr)

    def test_a_full_disk_loses_nothing_that_was_counted(self):
        # A file-size ulimit stands in for a full disk (writes past it fail with EFBIG). Each
        # batch closes its bag chunk, so every batch the summary counts is recovered by
        # `rosbag reindex`; before, a paced node's summary counted 27-29 batches of which
        # reindex recovered none, and simulate --bag printed only "Error seeking".
        limit = "ulimit -f 700; trap '' XFSZ; "  # 700 KiB; SIGXFSZ ignored, so writes fail instead
        bag = os.path.join(self.tmp, "full.bag")
        r = subprocess.run(["bash", "-c", limit + 'exec rosrun granular_langevin simulate "$0" --duration 2e5 '
                            '--samples-per-message 4096 --bag "$1" --json', scene("vibrated_1d_fig3.yaml"), bag],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=120, text=True)
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("--bag " + bag + ": Error writing to file", r.stderr)
        self.assertIn("rosbag reindex " + bag, r.stderr)
        summary = json.loads(r.stdout)  # the summary is still printed
        self.assertFalse(summary["bag_complete"])
        self.assertGreaterEqual(summary["bag_messages"], 2)
        self.assertEqual(summary["bag_samples"], 4096 * summary["bag_messages"])
        self.assertEqual(self.reindexed_samples(bag), summary["bag_samples"])
        # The node, paced (small batches every 50 wall ms), goes on streaming after its bag fails.
        bag, out = os.path.join(self.tmp, "full_node.bag"), os.path.join(self.tmp, "full_node.json")
        r = subprocess.run(["bash", "-c", limit + 'exec rosrun granular_langevin simulator __name:=full_disk '
                            '_scene:="$0" _duration:=2e5 _real_time_factor:=2e5 _bag:="$1" _summary_file:="$2"',
                            scene("vibrated_1d_fig3.yaml"), bag, out],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=120, text=True)
        self.assertEqual(r.returncode, 0, r.stdout[-3000:])
        self.assertIn("recording stopped, the run goes on", r.stdout)
        summary = json.load(open(out))
        self.assertFalse(summary["bag_complete"])
        self.assertGreater(summary["samples"], summary["bag_samples"])  # streamed on to the end
        self.assertGreater(summary["bag_samples"], 0)
        self.assertEqual(self.reindexed_samples(bag), summary["bag_samples"])

    def test_outputs_never_replace_existing_files(self):
        existing = os.path.join(self.tmp, "existing.bag")
        with open(existing, "w") as f:
            f.write("an earlier recording")
        both = os.path.join(self.tmp, "both.bag")
        for k, args, words in [(0, ["_bag:=" + existing], "exists; not overwritten"),
                               (1, ["_bag:=" + both, "_summary_file:=" + both], "give each output its own file")]:
            r = subprocess.run(["rosrun", "granular_langevin", "simulator", "__name:=clobber%d" % k,
                                "_scene:=" + scene("vibrated_1d_fig3.yaml"), "_duration:=100"] + args,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=60, text=True)
            self.assertEqual(r.returncode, 2, r.stdout[-2000:])
            self.assertIn(words, r.stdout)
        self.assertEqual(open(existing).read(), "an earlier recording")
        self.assertFalse(os.path.exists(both))
        # The launch files: bag:= and analysis_file:= on one path keep the bag, which the analyzer
        # refuses to replace with its summary.
        r = subprocess.run(["roslaunch", "granular_langevin", "vibrated_1d.launch", "real_time_factor:=0", "duration:=2e4", "record:=true",
                            "bag:=" + both, "analysis_file:=" + both], stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, timeout=240, text=True)
        with rosbag.Bag(both) as b:
            self.assertGreater(b.get_message_count("/telemetry/com"), 0, r.stdout[-2000:])
        # With overwrite:=true a recording replaces an earlier one.
        r = subprocess.run(["roslaunch", "granular_langevin", "vibrated_1d.launch", "real_time_factor:=0", "duration:=2e4", "record:=true",
                            "analyzer:=false", "bag:=" + existing, "overwrite:=true"], stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, timeout=240, text=True)
        with rosbag.Bag(existing) as b:
            self.assertGreater(b.get_message_count("/telemetry/com"), 0, r.stdout[-2000:])

    def test_a_stop_during_the_warm_up_ends_the_run_at_once(self):
        # SIGINT and SIGTERM used to wait out the warm-up (a 2e7 one: 23 s, then SIGKILL from
        # roslaunch and no summary).
        for sig in (signal.SIGINT, signal.SIGTERM):
            out = os.path.join(self.tmp, "warmup_%d.json" % sig)
            node = subprocess.Popen(["rosrun", "granular_langevin", "simulator", "__name:=long_warmup",
                                     "_scene:=" + scene("vibrated_1d_fig3.yaml"), "_warmup:=1e9",
                                     "_summary_file:=" + out], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    text=True)
            time.sleep(3.0)
            t0 = time.time()
            node.send_signal(sig)
            log = node.communicate(timeout=60)[0]
            self.assertLess(time.time() - t0, 2.0, log[-2000:])
            self.assertEqual(node.returncode, 0, log[-2000:])
            summary = json.load(open(out))
            self.assertTrue(summary["interrupted"])
            self.assertEqual(summary["samples"], 0)

    def test_bad_parameters_exit_non_zero_naming_the_key(self):
        cases = [("_restitution:=1.5", "restitution"), ("_real_time_factor:=-1", "real_time_factor"),
                 ("_N:=0", "N"), ("_scene:=/nonexistent.yaml", "scene"), ("_speed:=3", "speed"),
                 ("_summary_file:=/nonexistent/sim.json", "summary_file"),
                 ("_bag:=/nonexistent/run.bag", "bag"),
                 ("_samples_per_message:=1.5", "samples_per_message"),  # was run as 1
                 ("_overwrite:=abc", "overwrite"), ("_scene:=/tmp", "scene"),
                 ("_duration:=1e10", "duration")]  # past ROS time: aborted mid-run
        for k, (arg, key) in enumerate(cases):
            r = subprocess.run(["rosrun", "granular_langevin", "simulator", "__name:=bad%d" % k,
                                "_scene:=" + scene("vibrated_1d_fig3.yaml"), arg],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=60, text=True)
            self.assertEqual(r.returncode, 2, arg + ": " + r.stdout[-1500:])
            self.assertIn(key, r.stdout, arg)
            self.assertIn("FATAL", r.stdout, arg)
        # A bag the disk cannot hold is refused before the run, not found full in the middle of it.
        huge = os.path.join(self.tmp, "huge.bag")
        r = subprocess.run(["rosrun", "granular_langevin", "simulator", "__name:=bad_huge",
                            "_scene:=" + scene("vibrated_1d_fig3.yaml"), "_duration:=4e9", "_bag:=" + huge],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=60, text=True)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("GB free", r.stdout)
        self.assertIn("bag", r.stdout)
        r = subprocess.run(["rosrun", "granular_langevin", "simulate", scene("vibrated_1d_fig3.yaml"),
                            "--duration", "4e9", "--bag", huge], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, timeout=60, text=True)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("GB of telemetry", r.stderr)
        self.assertFalse(os.path.exists(huge))
        for k, (arg, key) in enumerate([("_bands:=8:2", "bands"), ("_window:=-5", "window"),
                                        ("_segment_length:=10", "segment_length"), ("_max_duty:=0", "max_duty"),
                                        ("_summary_file:=/nonexistent/a.json", "summary_file"),
                                        ("_segment_length:=-1", "segment_length"), ("_hann:=abc", "hann"),
                                        ("_partial:=yes", "partial"),
                                        ("_window:=1000.5", "window")]):
            r = subprocess.run(["rosrun", "granular_langevin", "analyzer", "__name:=bad_analyzer%d" % k, arg],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=60, text=True)
            self.assertEqual(r.returncode, 2, arg)
            self.assertIn(key, r.stdout, arg)


if __name__ == "__main__":
    rospy.init_node("test_cli")
    rostest.rosrun("granular_langevin", "cli", Cli)

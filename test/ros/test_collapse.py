#!/usr/bin/python3
"""A collapsed stream end to end: /stream_end (latched) says when and why the stream stopped, the
analyzer refuses it (LangevinFit.refused, diagnostics ERROR), the bag carries the same end, and
analyze_bag exits 2 on it unless --before-collapse."""
import json
import os
import subprocess
import time
import unittest

import rosbag
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from granular_langevin.msg import StreamEnd

BAG = "/tmp/granular_langevin_collapse.bag"
SUMMARY = "/tmp/granular_langevin_collapse_analyzer.json"




class Collapse(unittest.TestCase):
    def test_1_the_end_is_latched_and_says_collapse(self):
        end = rospy.wait_for_message("/stream_end", StreamEnd, timeout=90.0)
        self.assertTrue(end.collapsed)
        self.assertEqual(end.stop_reason, "collapsed")
        self.assertFalse(end.complete)
        self.assertGreater(end.samples, 64)
        self.assertIn("inelastic collapse", end.note)
        self.assertGreater(end.header.stamp.to_sec(), 10.0)

    def test_2_the_analyzer_refuses_it(self):
        # Its fits are not latched (the refused one may have gone before this subscribed): its
        # summary file has the last analysis, the same record.
        deadline, summary = time.time() + 60.0, {}
        while time.time() < deadline and not summary.get("refused"):
            try:
                with open(SUMMARY) as f:
                    summary = json.load(f)
            except (OSError, ValueError):
                pass
            time.sleep(0.2)
        self.assertTrue(summary.get("refused"), summary)
        self.assertFalse(summary["ok"])
        self.assertIn("inelastic collapse", summary["message"])
        self.assertIn("before_collapse", summary["message"])
        self.assertTrue(summary["stream_end"]["collapsed"])

        # Diagnostics are not latched either: recorded from before the stream started.
        deadline = time.time() + 30.0
        while time.time() < deadline and not any("collapsed" in s.message for s in ANALYZER_ERRORS):
            time.sleep(0.2)
        self.assertTrue(any("collapsed" in s.message for s in ANALYZER_ERRORS), "no ERROR from the analyzer")

    def test_3_the_bag_carries_it_and_analyze_bag_refuses_it(self):
        deadline = time.time() + 60.0
        end = None
        while time.time() < deadline and end is None:  # the bag is readable once closed
            try:
                with rosbag.Bag(BAG) as bag:
                    ends = [m for _, m, _ in bag.read_messages(topics=["/stream_end"])]
                    end = ends[-1] if ends else None
            except Exception:  # still being written
                time.sleep(0.5)
        self.assertIsNotNone(end, "no /stream_end in " + BAG)
        self.assertTrue(end.collapsed)
        env = dict(os.environ, PATH="/usr/bin:" + os.environ.get("PATH", ""))
        refused = subprocess.run(["rosrun", "granular_langevin", "analyze_bag", BAG, "--json"],
                                 capture_output=True, text=True, env=env, timeout=60)
        self.assertEqual(refused.returncode, 2, refused.stderr)
        self.assertIn("inelastic collapse at t = ", refused.stderr)
        self.assertIn("--before-collapse", refused.stderr)
        before = subprocess.run(["rosrun", "granular_langevin", "analyze_bag", BAG, "--json",
                                 "--before-collapse", "--band", "0.05:30"],
                                capture_output=True, text=True, env=env, timeout=60)
        self.assertNotEqual(before.returncode, 2, before.stderr)
        self.assertIn('"refused":false', before.stdout)
        self.assertIn('"collapsed":true', before.stdout)  # the end still travels with it


ANALYZER_ERRORS = []


def record_diagnostics(msg):
    ANALYZER_ERRORS.extend(s for s in msg.status if "analyzer" in s.name and s.level == DiagnosticStatus.ERROR)


if __name__ == "__main__":
    rospy.init_node("test_collapse", anonymous=True)
    # Listening before the stream starts: the simulator waits for two telemetry subscribers,
    # the analyzer and these.
    subs = [rospy.Subscriber("/diagnostics", DiagnosticArray, record_diagnostics),
            rospy.Subscriber("/telemetry/com", rospy.AnyMsg, lambda m: None),
            rospy.Subscriber("/telemetry/plate", rospy.AnyMsg, lambda m: None)]
    rostest.rosrun("granular_langevin", "collapse", Collapse)

#!/usr/bin/python3
"""What a thermal-wall 2D scene publishes: no plate topics, an x channel, 2D particle states,
markers only on request; the pause / resume services; the status rate is checked by hztest."""
import os
import threading
import time
import unittest

import rosbag
import rospy
import rostest
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from granular_langevin.msg import HorizontalTelemetry, ParticleStates2D, SimStatus


class SceneTopics(unittest.TestCase):
    def test_thermal_2d_scene_leaves_out_the_plate(self):
        rospy.wait_for_message("/status", SimStatus, timeout=60.0)
        topics = dict(rospy.get_published_topics())
        self.assertNotIn("/telemetry/plate", topics)
        self.assertNotIn("/plate_status", topics)
        self.assertEqual(topics.get("/telemetry/horizontal"), "granular_langevin/HorizontalTelemetry")
        self.assertEqual(topics.get("/particles"), "granular_langevin/ParticleStates2D")

    def test_2d_states_and_markers(self):
        states = rospy.wait_for_message("/particles", ParticleStates2D, timeout=60.0)
        self.assertEqual(len(states.x), 200)
        self.assertTrue(all(0.0 <= x < states.width for x in states.x))
        self.assertTrue(all(z >= 0.5 - 1e-9 for z in states.z))  # above the wall
        markers = rospy.wait_for_message("/markers", MarkerArray, timeout=60.0)
        self.assertEqual(len(markers.markers[0].points), 200)
        h = rospy.wait_for_message("/telemetry/horizontal", HorizontalTelemetry, timeout=60.0)
        self.assertGreater(len(h.E_K_x), 0)

    def test_pause_stops_simulated_time_and_resume_restarts_it(self):
        rospy.wait_for_service("/simulator/pause", timeout=60.0)
        pause = rospy.ServiceProxy("/simulator/pause", Trigger)
        resume = rospy.ServiceProxy("/simulator/resume", Trigger)
        self.assertTrue(pause().success)
        threading.Event().wait(0.3)
        a = rospy.wait_for_message("/status", SimStatus, timeout=10.0)
        threading.Event().wait(0.5)
        b = rospy.wait_for_message("/status", SimStatus, timeout=10.0)
        self.assertTrue(a.paused and b.paused)
        self.assertEqual(a.sim_time, b.sim_time)
        self.assertTrue(resume().success)
        threading.Event().wait(0.5)
        c = rospy.wait_for_message("/status", SimStatus, timeout=10.0)
        self.assertFalse(c.paused)
        self.assertGreater(c.sim_time, b.sim_time)

    def test_reset_restarts_from_the_end_of_the_warm_up(self):
        rospy.wait_for_service("/simulator/reset", timeout=60.0)
        rolled = "/tmp/granular_langevin_scene_topics_reset1.bag"
        if os.path.exists(rolled):
            os.remove(rolled)  # from an earlier run: this reset must make it
        threading.Event().wait(1.0)
        before = rospy.wait_for_message("/status", SimStatus, timeout=10.0)
        self.assertTrue(rospy.ServiceProxy("/simulator/reset", Trigger)().success)
        # A new segment, warmed up on its own thread: sample indices restart at 0, the clock goes
        # on (never back), and the segment's own time starts again from its warm-up's end.
        deadline = time.time() + 30
        after = rospy.wait_for_message("/status", SimStatus, timeout=10.0)
        while (after.segment < 2 or after.warming_up) and time.time() < deadline:
            after = rospy.wait_for_message("/status", SimStatus, timeout=10.0)
        self.assertEqual(after.segment, 2)
        self.assertLess(after.samples, before.samples)
        self.assertGreaterEqual(after.sim_time, before.sim_time)
        self.assertLess(after.segment_time, before.segment_time)
        # The simulator's bag: the stream before the reset is closed, whole, in a bag of its own
        # (one contiguous stream from index 0); the new stream goes to OUT_reset1.bag.
        old = "/tmp/granular_langevin_scene_topics.bag"
        with rosbag.Bag(old) as bag:  # raises if the bag was not closed
            expected = 0
            for _, m, _ in bag.read_messages(topics=["/telemetry/com"]):
                self.assertEqual(m.first_sample, expected)
                expected += len(m.Z)
            self.assertGreaterEqual(expected, before.samples)
        self.assertTrue(os.path.isfile(rolled))


if __name__ == "__main__":
    rospy.init_node("test_scene_topics")
    rostest.rosrun("granular_langevin", "scene_topics", SceneTopics)

#!/usr/bin/python3
"""Telemetry over a real roscore at real_time_factor 0: >= 1e6 samples with no sequence gap,
stamps equal simulated time, /clock monotonic, plate batches aligned, 1D messages without x,
a status of plottable scalars. Every subscriber is up before the simulator starts streaming
(it waits for its telemetry subscribers)."""
import math
import threading
import time
import unittest

import rospy
import rostest
from rosgraph_msgs.msg import Clock

from granular_langevin.msg import ComTelemetry, PlateTelemetry, ParticleStates1D, SimStatus


class Telemetry(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.expected = rospy.get_param("~expected_samples")
        cls.warmup = rospy.get_param("~warmup")
        cls.lock = threading.Lock()
        cls.com, cls.plate, cls.clocks, cls.particles, cls.status = [], [], [], [], []
        cls.clock_wall = []  # wall time of each /clock message [s]
        done = threading.Event()

        def on_com(m):
            with cls.lock:
                cls.com.append((m.first_sample, len(m.Z), m.t_first, m.sample_interval,
                                m.header.stamp.to_nsec()))
                if m.first_sample + len(m.Z) >= cls.expected:
                    done.set()

        def on_clock(m):
            cls.clocks.append(m.clock.to_nsec())
            cls.clock_wall.append(time.monotonic())

        def on_plate(m):
            with cls.lock:
                cls.plate.append(m.first_sample)

        subs = [rospy.Subscriber("/telemetry/com", ComTelemetry, on_com, queue_size=None),
                rospy.Subscriber("/telemetry/plate", PlateTelemetry, on_plate, queue_size=None),
                rospy.Subscriber("/clock", Clock, on_clock, queue_size=None),
                rospy.Subscriber("/particles", ParticleStates1D, cls.particles.append, queue_size=None),
                rospy.Subscriber("/status", SimStatus, cls.status.append, queue_size=None)]
        cls.topics = {}
        for _ in range(600):  # the simulator's topics, seen while it runs
            cls.topics = dict(rospy.get_published_topics())
            if "/telemetry/com" in cls.topics:
                break
            threading.Event().wait(0.1)
        cls.finished = done.wait(timeout=240.0)
        threading.Event().wait(1.0)  # the last callbacks
        for s in subs:
            s.unregister()

    def test_contiguous_samples_stamped_in_sim_time(self):
        self.assertTrue(self.finished, "telemetry did not reach %d samples" % self.expected)
        with self.lock:
            nxt = 0
            for first, n, t_first, dt, stamp in self.com:
                self.assertEqual(first, nxt, "sequence gap before sample %d" % first)
                self.assertAlmostEqual(t_first, self.warmup + first * dt, delta=1e-9 * (1 + t_first))
                # header stamp = simulated time of the last sample (ros::Time: 1 ns resolution)
                self.assertLessEqual(abs(stamp - round((t_first + (n - 1) * dt) * 1e9)), 2)
                nxt = first + n
            self.assertGreaterEqual(nxt, 1000000)
            self.assertEqual(nxt, self.expected)
            self.assertEqual(self.plate, [c[0] for c in self.com])  # plate batches aligned

    def test_clock_is_monotonic(self):
        self.assertGreater(len(self.clocks), 10)
        self.assertTrue(all(b >= a for a, b in zip(self.clocks, self.clocks[1:])), "/clock went back")
        self.assertGreaterEqual(self.clocks[-1], int(self.warmup * 1e9))

    def test_clock_ticks_at_most_100_hz_at_full_speed(self):
        # At real_time_factor 0 each tick costs the engine's thread a send() per sim-time node.
        # Ticks forced at the start and the end aside, ~100 Hz of wall time.
        span = self.clock_wall[-1] - self.clock_wall[0]
        self.assertGreater(span, 0.1)
        self.assertLess((len(self.clock_wall) - 3) / span, 120.0)

    def test_1d_messages_have_no_x(self):
        self.assertGreater(len(self.particles), 0)
        msg = self.particles[-1]
        self.assertEqual(len(msg.z), 100)
        self.assertNotIn("x", msg.__slots__)
        self.assertNotIn("v_x", msg.__slots__)
        self.assertNotIn("/telemetry/horizontal", self.topics)  # no x channel in 1D
        self.assertEqual(self.topics.get("/telemetry/plate"), "granular_langevin/PlateTelemetry")
        self.assertEqual(self.topics.get("/particles"), "granular_langevin/ParticleStates1D")

    def test_status_is_plottable_scalars(self):
        self.assertGreater(len(self.status), 0)
        msg = self.status[-1]
        for name, kind in zip(msg.__slots__, msg._slot_types):
            if name != "header":
                self.assertNotIn("[", kind, name)  # no arrays
                self.assertNotEqual(kind, "string", name)
        self.assertTrue(math.isfinite(msg.Z))
        self.assertLess(abs(msg.energy_residual), 1e-9)
        # stamped in simulated time
        self.assertAlmostEqual(msg.header.stamp.to_sec(), msg.sim_time, delta=1e-6 * msg.sim_time)


if __name__ == "__main__":
    rospy.init_node("test_telemetry")
    rostest.rosrun("granular_langevin", "telemetry", Telemetry)

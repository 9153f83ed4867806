#!/usr/bin/python3
"""Seeded fuzzing of everything a user or another node can hand the suite: scene files, command
lines, damaged bags, and bad messages to a live analyzer. Each case must end in a clear error
(exit 2, one line naming the input) or in a correct result: never a crash (a signal, exit 1 with
no message, an abort), never a hang, never a file clobbered or a counted sample lost. The table
it prints is the one in docs/reliability.md."""
import json
import math
import os
import random
import shutil
import signal
import stat
import struct
import subprocess
import tempfile
import threading
import time
import unittest
from concurrent.futures import ThreadPoolExecutor

import dynamic_reconfigure.client
import rosbag
import rospy
import rostest

from std_msgs.msg import String

from granular_langevin.msg import ComTelemetry, PlateTelemetry, SceneInfo, SimStatus

SCENES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "config", "scenes")
SEED = int(os.environ.get("FUZZ_SEED", "20261223"))
CASES = {"scenes": 240, "cli": 300, "bags": 656, "messages": 260, "knobs": 40, "kills": 4, "mixed": 4}  # 1504
HANG_SECONDS = 30.0  # a case still running then is a hang
STOP_SECONDS = 2.0  # SIGINT or SIGTERM ends every process within this, whatever it is doing [wall s]
# Values a careless or hostile file may hold: every one must be refused or run correctly.
NASTY = [-1, 0, 1e-320, 1e-300, 1e308, -1e308, 2 ** 63, 2 ** 64, 1.5, 1.0000001, "abc", "",
         "0x10", ".nan", ".inf", "-.inf", "[1, 2]", "{a: 1}", "null", "true", "1e30", "~"]
KEYS = ["dimension", "N", "restitution", "duration", "warmup", "seed", "mass", "diameter", "gravity",
        "tc", "max_events", "blocks", "initial_temperature", "sample_interval", "L_hat", "width",
        "boundary.type", "boundary.Gamma", "boundary.omega", "boundary.amplitude", "boundary.restitution",
        "boundary.Lambda", "boundary.temperature"]
TABLE = {}


def top_level_chunks(data):
    """(start, end) of each chunk record of a bag (format 2.0), from its record headers."""
    pos, chunks = len(b"#ROSBAG V2.0\n"), []
    while pos + 4 <= len(data):
        header_length = struct.unpack_from("<I", data, pos)[0]
        header = data[pos + 4:pos + 4 + header_length]
        if pos + 8 + header_length > len(data):
            break
        end = pos + 8 + header_length + struct.unpack_from("<I", data, pos + 4 + header_length)[0]
        if b"op=\x05" in header:
            chunks.append((pos, end))
        pos = end
    return chunks


def tally(category, outcome):
    TABLE.setdefault(category, {"cases": 0, "ran": 0, "clear errors": 0, "crashes": 0, "hangs": 0,
                                "data lost": 0})
    TABLE[category]["cases"] += 1
    TABLE[category][outcome] += 1


def run(args, timeout=HANG_SECONDS, shell_prefix=""):
    """(returncode, stdout, stderr), or None for a hang."""
    try:
        if shell_prefix:
            r = subprocess.run(["bash", "-c", shell_prefix + 'exec "$@"', "fuzz"] + args, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, timeout=timeout)
        else:
            r = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None
    return r.returncode, r.stdout.decode(errors="replace"), r.stderr.decode(errors="replace")


def run_all(commands, shell_prefix):
    """run() of each argument list, two at a time (the CI machine's cores), in their order."""
    with ThreadPoolExecutor(max_workers=max(1, min(2, os.cpu_count() or 1))) as pool:
        return list(pool.map(lambda args: run(args, shell_prefix=shell_prefix), commands))


def judge(case, result, tool, clean_codes=(0,)):
    """The outcome of one command: ran, clear errors (exit 2 and a message naming the tool), or
    a crash (a signal, or any other exit code) or a hang. Returns (outcome, detail)."""
    if result is None:
        return "hangs", case
    code, out, err = result
    if code in clean_codes:
        return "ran", None
    if code == 2 and err.strip() and (err.startswith(tool + ":") or err.startswith("--")):
        return "clear errors", None
    return "crashes", "%s: exit %d: %s" % (case, code, err.strip()[-300:])


class Fuzz(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="gl_fuzz_")
        cls.rng = random.Random(SEED)
        cls.failures = []
        cls.bin = subprocess.run(["catkin_find", "--first-only", "--libexec", "granular_langevin", "simulate"],
                                 stdout=subprocess.PIPE, text=True).stdout.strip()
        cls.bin = os.path.dirname(cls.bin)
        # One small bag per shipped scene kind to damage.
        cls.bags = []
        for scene, duration in (("vibrated_1d_fig3.yaml", "2e4"), ("thermal_2d_fig6.yaml", "400")):
            path = os.path.join(cls.tmp, scene.replace(".yaml", ".bag"))
            r = run([cls.simulate(), os.path.join(SCENES, scene), "--duration", duration,
                     "--samples-per-message", "2048", "--bag", path, "--json"], timeout=120)
            assert r and r[0] == 0, r
            cls.bags.append(path)
        # Special files, made privately in the scratch directory (never a system path): every path
        # an option or argument takes meets them. The device has /dev/null's numbers.
        cls.special = [os.path.join(cls.tmp, n) for n in ("fifo", "a_directory", "link.bag")]
        os.mkfifo(cls.special[0])
        os.mkdir(cls.special[1])
        os.symlink(cls.bags[0], cls.special[2])  # an output through it would clobber a bag
        try:
            device = os.path.join(cls.tmp, "null_device")
            os.mknod(device, stat.S_IFCHR | 0o600, os.makedev(1, 3))
            cls.special.append(device)
        except PermissionError:  # not root: no device
            pass
        # A bag of another package: no scene, no telemetry.
        cls.other_bag = os.path.join(cls.tmp, "chatter.bag")
        with rosbag.Bag(cls.other_bag, "w") as b:
            for i in range(10):
                b.write("/chatter", String(data="hello %d" % i), rospy.Time(1 + i))
        cls.bag_bytes = {p: open(p, "rb").read() for p in cls.bags}
        # What each undamaged bag analyses to: a damaged one must say so or give exactly this.
        cls.reference = {}
        for path in cls.bags:
            r = run([cls.analyze_bag(), path, "--json"], timeout=120)
            assert r and r[0] in (0, 3), r
            cls.reference[path] = json.loads(r[1])

    @classmethod
    def simulate(cls):
        return os.path.join(cls.bin, "simulate")

    @classmethod
    def analyze_bag(cls):
        return os.path.join(cls.bin, "analyze_bag")

    @classmethod
    def tearDownClass(cls):
        lines = ["| category | cases | ran correctly | clear errors | crashes | hangs | data lost |",
                 "|---|---|---|---|---|---|---|"]
        for name, t in TABLE.items():
            lines.append("| %s | %d | %d | %d | %d | %d | %d |" % (name, t["cases"], t["ran"], t["clear errors"],
                                                               t["crashes"], t["hangs"], t["data lost"]))
        print("\nfuzz table (seed %d):\n%s" % (SEED, "\n".join(lines)))
        with open(os.path.join(cls.tmp, "table.md"), "w") as f:
            f.write("\n".join(lines) + "\n")
        shutil.copy(os.path.join(cls.tmp, "table.md"), os.path.join(tempfile.gettempdir(), "granular_langevin_fuzz.md"))

    def record(self, category, outcome, detail):
        tally(category, outcome)
        if outcome in ("crashes", "hangs", "data lost"):
            self.failures.append((category, outcome, detail))

    # ---- scene files ------------------------------------------------------------------------
    def mutated_scene(self, rng):
        base = open(os.path.join(SCENES, rng.choice(sorted(os.listdir(SCENES))))).read()
        lines = [l for l in base.splitlines() if l.strip() and not l.lstrip().startswith("#")]
        kind = rng.randrange(7)
        if kind == 0:  # a key set to a nasty value (added if absent)
            key = rng.choice(KEYS)
            value = rng.choice(NASTY)
            if key.startswith("boundary."):
                lines.append("  %s: %s" % (key.split(".")[1], value)) if "boundary:" in base else None
            else:
                lines.insert(0, "%s: %s" % (key, value))
        elif kind == 1:  # a line dropped
            del lines[rng.randrange(len(lines))]
        elif kind == 2:  # a key given twice
            top = [l for l in lines if not l.startswith(" ") and ":" in l and not l.endswith(":")]
            lines.append(rng.choice(top).split(":")[0] + ": " + str(rng.choice(NASTY)))
        elif kind == 3:  # a second document, or a non-scalar key
            lines.append(rng.choice(["---\nN: 3", "? [1, 2]\n: 3", "{a: 1}: 2", "&x a: *x"]))
        elif kind == 4:  # truncated mid-file
            text = "\n".join(lines)
            return text[:rng.randrange(len(text))]
        elif kind == 5:  # random bytes
            return bytes(rng.randrange(256) for _ in range(rng.randrange(1, 400))).decode("latin-1")
        else:  # a value's digits scrambled
            k = rng.randrange(len(lines))
            key, _, value = lines[k].partition(":")
            lines[k] = key + ": " + "".join(rng.choice("0123456789.e-+x") for _ in range(rng.randrange(1, 8)))
        return "\n".join(lines) + "\n"

    def test_scenes(self):
        rng = random.Random(self.rng.random())
        cases = []
        for k in range(CASES["scenes"]):
            text = self.mutated_scene(rng)
            # Bounded runs: a valid mutant must finish, so a hang is a defect, not a long run.
            path = os.path.join(self.tmp, "scene%d.yaml" % k)
            with open(path, "w", encoding="latin-1") as f:
                f.write(text)
            if "max_wall_seconds" not in text:
                text += "\nmax_wall_seconds: 5\n"  # a valid mutant (warmup: 9e99) then still ends
            with open(path, "w", encoding="latin-1") as f:
                f.write(text)
            limits = ["--duration", "50"] if rng.random() < 0.5 else []
            cases.append(("scene %d (%r)" % (k, text[-160:]), [self.simulate(), path, "--json"] + limits))
        results = run_all([args for _, args in cases], shell_prefix="ulimit -v 8000000; ")
        for (case, _), r in zip(cases, results):
            outcome, detail = judge(case, r, "simulate")
            self.record("scene files", outcome, detail)
        self.assertFalse([f for f in self.failures if f[0] == "scene files"], self.failures)

    # ---- command lines ----------------------------------------------------------------------
    def test_command_lines(self):
        rng = random.Random(self.rng.random())
        scene = os.path.join(SCENES, "vibrated_1d_fig3.yaml")
        opts = {"simulate": ["--duration", "--seed", "--samples-per-message", "--profile", "--bag"],
                "analyze_bag": ["--band", "--window", "--segment-length"]}
        values = ["-1", "0", "1.5", "0x10", "inf", "nan", "1e400", "9223372036854775807",
                  "18446744073709551615", "", "0.2:8x", "0.2:8:9", "8:2", "1e3", "200", "64", "abc", "/dev/full",
                  "/nonexistent/x", scene] + self.special
        keep = ("", "/dev/full", "/nonexistent/x", scene) + tuple(self.special)
        for k in range(CASES["cli"]):
            tool = rng.choice(["simulate", "analyze_bag"])
            inputs = self.bags if rng.random() < 0.8 else self.special + [self.other_bag]
            args = [scene, "--duration", "100"] if tool == "simulate" else [rng.choice(inputs)]
            for _ in range(rng.randrange(1, 3)):
                args += [rng.choice(opts[tool]), rng.choice(values)]
            if "--bag" in args:  # keep outputs inside the scratch directory (never the scene)
                i = args.index("--bag") + 1
                if i < len(args) and args[i] not in keep:
                    args[i] = os.path.join(self.tmp, "cli%d.bag" % k)
            before = open(scene, "rb").read()
            r = run([self.simulate() if tool == "simulate" else self.analyze_bag()] + args)
            outcome, detail = judge("%s %s" % (tool, " ".join(args)), r, tool, clean_codes=(0, 3))
            if open(scene, "rb").read() != before:
                outcome, detail = "data lost", "the scene file changed: " + " ".join(args)
            for path, data in self.bag_bytes.items():  # an output followed the symlink onto it
                if open(path, "rb").read() != data:
                    outcome, detail = "data lost", "%s changed: %s" % (path, " ".join(args))
                    with open(path, "wb") as f:
                        f.write(data)
            self.record("command lines", outcome, detail)
        self.assertFalse([f for f in self.failures if f[0] == "command lines"], self.failures)

    # ---- damaged bags -----------------------------------------------------------------------
    def test_damaged_bags(self):
        rng = random.Random(self.rng.random())
        cases = []
        for k in range(CASES["bags"]):
            source = rng.choice(self.bags)
            data = bytearray(open(source, "rb").read())
            kind = rng.randrange(11)
            chunks = top_level_chunks(bytes(data))
            edits = [(a, b) for a, b in ((b"mass: 1\n", b"mass: 2\n"), (b"N: 100\n", b"N: 900\n"),
                                         (b"restitution: 0.99\n", b"restitution: 0.98\n")) if a in data]
            if (kind in (4, 5, 6) and len(chunks) < 3) or (kind == 7 and not edits):
                kind = 3
            if kind == 6:  # cut at a chunk's end, as a writer killed there leaves it
                data = data[:rng.choice(chunks[:-1])[1]]
            elif kind == 7:  # the scene's text edited: another physics under the same samples
                a, b = rng.choice(edits)
                at = data.find(a)
                data[at:at + len(a)] = b
            elif kind == 8:  # a bag of another package
                data = bytearray(open(self.other_bag, "rb").read())
            elif kind in (9, 10):  # batches written twice or out of order: kept once, by index
                data = self.rewritten(source, rng, duplicate=kind == 9)
            elif kind == 4:  # a chunk duplicated in place: every later offset moves
                a, b = chunks[rng.randrange(len(chunks))]
                data = data[:b] + data[a:b] + data[b:]
            elif kind == 5:  # two neighbouring chunks of unequal sizes swapped: the index points into them
                unequal = [i for i in range(len(chunks) - 1)
                           if chunks[i][1] - chunks[i][0] != chunks[i + 1][1] - chunks[i + 1][0]]
                i = rng.choice(unequal)
                (a, b), (c, d) = chunks[i], chunks[i + 1]
                data = data[:a] + data[c:d] + data[b:c] + data[a:b] + data[d:]
            elif kind == 0:  # a 4-byte field (a length, a count, an offset) set to a random value
                at = rng.randrange(len(data) - 4)
                data[at:at + 4] = struct.pack("<I", rng.choice([0, 1, 0x7fffffff, 0xffffffff, rng.randrange(2 ** 32)]))
            elif kind == 1:  # 4 KB zeroed
                at = rng.randrange(len(data) - 4096)
                data[at:at + 4096] = bytes(4096)
            elif kind == 2:  # cut short
                data = data[:rng.randrange(len(data))]
            else:  # bytes flipped
                for _ in range(rng.randrange(1, 16)):
                    data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
            path = os.path.join(self.tmp, "damaged%d.bag" % k)
            with open(path, "wb") as f:
                f.write(data)
            cases.append((k, kind, source, path))
        # An address-space ulimit: a damaged length that asks for gigabytes fails as a crash.
        results = run_all([[self.analyze_bag(), c[3], "--json"] for c in cases], shell_prefix="ulimit -v 3000000; ")
        for (k, kind, source, path), r in zip(cases, results):
            outcome, detail = judge("bag %d (kind %d)" % (k, kind), r, "analyze_bag", clean_codes=(0, 3))
            if outcome == "ran":  # damage that changes nothing analysed (an unused index field)
                result = json.loads(r[1])
                # A batch written twice is counted as such (repeated_samples), and otherwise unseen.
                skip = ("analysis_wall_seconds", "repeated_samples") if kind == 9 else ("analysis_wall_seconds",)
                keep = lambda j: {key: v for key, v in j.items() if key not in skip}
                if keep(result) != keep(self.reference[source]):
                    outcome, detail = "data lost", "bag %d (kind %d) analysed to other numbers, rc 0" % (k, kind)
            self.record("damaged bags", outcome, detail)
        self.assertFalse([f for f in self.failures if f[0] == "damaged bags"], self.failures)

    def rewritten(self, source, rng, duplicate):
        """The bag's messages written again as they were (raw, with their connection headers),
        but for a few telemetry messages written twice or moved a few batches later. A reader
        takes a bag's messages in time order, so a moved or repeated one takes the time of the
        message it follows."""
        with rosbag.Bag(source) as b:
            msgs = [list(m) for m in b.read_messages(raw=True, return_connection_header=True)]
        batches = [i for i, m in enumerate(msgs) if m[0].startswith("/telemetry/") and m[0] != "/telemetry/checksum"]
        for _ in range(rng.randrange(1, 4)):
            i = rng.choice(batches)
            if duplicate:  # again, right after or at the end
                at = rng.choice([i + 1, len(msgs)])
                m = list(msgs[i])
            else:  # behind up to 8 later messages (the record holds 16 batches ahead of a missing one)
                m = msgs.pop(i)
                at = min(len(msgs), i + rng.randrange(1, 9))
            m[2] = msgs[at - 1][2]
            msgs.insert(at, m)
        path = os.path.join(self.tmp, "rewritten.bag")
        with rosbag.Bag(path, "w") as out:
            for topic, raw, stamp, header in msgs:
                out.write(topic, raw, stamp, raw=True, connection_header=header)
        return bytearray(open(path, "rb").read())

    # ---- messages to a live analyzer ---------------------------------------------------------
    def test_messages_to_a_live_analyzer(self):
        rng = random.Random(self.rng.random())
        out = os.path.join(self.tmp, "fuzz_analyzer.json")
        env = dict(os.environ, ROS_NAMESPACE="fuzz")
        node = subprocess.Popen([os.path.join(self.bin, "analyzer"), "_summary_file:=" + out], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        scene_pub = rospy.Publisher("/fuzz/scene", SceneInfo, queue_size=100)
        com_pub = rospy.Publisher("/fuzz/telemetry/com", ComTelemetry, queue_size=100)
        plate_pub = rospy.Publisher("/fuzz/telemetry/plate", PlateTelemetry, queue_size=100)
        deadline = time.time() + 30
        while time.time() < deadline and min(p.get_num_connections() for p in (scene_pub, com_pub, plate_pub)) == 0:
            time.sleep(0.1)
        with rosbag.Bag(self.bags[0]) as b:
            msgs = [(t, m) for t, m, _ in b.read_messages(topics=["/scene", "/telemetry/com", "/telemetry/plate"])]
        scene = next(m for t, m in msgs if t == "/scene")
        yaml_bad = ["? [1, 2]\n: 3\n", "", "N: [", "\x00\xff", scene.yaml + "\n---\nN: 3\n",
                    scene.yaml.replace("N: 100", "N: 1000000000000"), "{a: 1}: 2\n"]
        numbers = [float("nan"), float("inf"), -float("inf"), 1e20, -1.0, 0.0, 1e308]
        sent_bad = 0
        scene_pub.publish(scene)
        time.sleep(0.5)
        for k in range(CASES["messages"]):
            kind = rng.randrange(3)
            if kind == 0:
                m = SceneInfo(yaml=rng.choice(yaml_bad), dimension=1, N=100,
                              sample_interval=rng.choice(numbers + [scene.sample_interval]))
                if m.yaml == scene.yaml and m.sample_interval == scene.sample_interval:
                    m.sample_interval = float("nan")
                scene_pub.publish(m)
            else:
                good = next(m for t, m in msgs if t == ("/telemetry/com" if kind == 1 else "/telemetry/plate"))
                n = rng.randrange(1, 50)
                if kind == 1:
                    m = ComTelemetry(first_sample=good.first_sample, t_first=good.t_first,
                                     sample_interval=good.sample_interval, Z=list(good.Z[:n]),
                                     V_z=list(good.V_z[:n]), E_K=list(good.E_K[:n]))
                    field = rng.choice(["t_first", "sample_interval", "first_sample", "Z", "E_K", "length"])
                else:
                    m = PlateTelemetry(first_sample=good.first_sample, phase=list(good.phase[:n]), work=list(good.work[:n]))
                    field = rng.choice(["first_sample", "phase", "work", "length"])
                if field == "first_sample":
                    m.first_sample = rng.choice([2 ** 60, 2 ** 64 - 1])
                elif field == "length":
                    getattr(m, "Z" if kind == 1 else "phase").append(1.0)
                elif field in ("Z", "E_K", "phase"):
                    getattr(m, field)[rng.randrange(n)] = rng.choice([float("nan"), float("inf"), -1e10])
                elif field == "work":  # any finite work is possible: only a non-number is bad
                    m.work[rng.randrange(n)] = rng.choice([float("nan"), float("inf"), -float("inf")])
                else:
                    setattr(m, field, rng.choice(numbers))
                (com_pub if kind == 1 else plate_pub).publish(m)
            sent_bad += 1
            time.sleep(0.02)
        # Then the good stream: it must be analysed whole.
        for t, m in msgs:
            if t != "/scene":
                (com_pub if t == "/telemetry/com" else plate_pub).publish(m)
                time.sleep(0.02)
        time.sleep(2.5)
        alive = node.poll() is None
        node.send_signal(signal.SIGINT)
        try:
            log = node.communicate(timeout=60)[0]
        except subprocess.TimeoutExpired:
            node.kill()
            log = node.communicate()[0]
            alive = False
        result = json.load(open(out)) if os.path.exists(out) else {}
        for k in range(CASES["messages"]):
            if not alive or node.returncode != 0:
                self.record("live messages", "crashes", log[-1500:])
            elif k < result.get("rejected_messages", 0):
                self.record("live messages", "clear errors", None)
            else:
                self.record("live messages", "data lost", "a bad message was taken: %r" % result)
        samples = sum(len(m.Z) for t, m in msgs if t == "/telemetry/com")
        self.assertEqual(result.get("produced_samples", result.get("com_received_samples")), samples, log[-2000:])
        self.assertEqual(result.get("com_received_samples"), samples, log[-2000:])
        self.assertFalse([f for f in self.failures if f[0] == "live messages"], self.failures)

    # ---- knobs of a running simulator ----------------------------------------------------------
    def test_knobs(self):
        # Every float knob at NaN, the infinities, its range's edges and just beyond them, and wild
        # values: the call must return, the node stay up and keep its /status, and the value in
        # force be the new one where it is allowed and the old one where not (never a NaN).
        rng = random.Random(self.rng.random())
        values = [float("nan"), float("inf"), -float("inf"), 0.0, -1.0, 1e-300, 1e-6, 0.5, 1.0, 1.0000001, 9.99,
                  10.0, 100.0, 100.1, 3600.0, 3601.0, 1e12, 1.1e12, 1e308, -1e308]
        allowed = {"real_time_factor": lambda v: 0 <= v <= 1e12, "seconds_per_c_over_g": lambda v: 0 <= v <= 3600,
                   "status_rate": lambda v: 10 <= v <= 100}
        # The last change of each run is its stiffest (a near-frozen pile: millions of events per
        # time unit in its new warm-up), and the stop that follows must still take STOP_SECONDS.
        for scene, ns, knobs, stiffest in (("vibrated_1d_fig3.yaml", "fuzz_plate",
                                            ["real_time_factor", "seconds_per_c_over_g", "status_rate", "restitution",
                                             "Gamma", "omega"], ("Gamma", 1e-6)),
                                           ("thermal_2d_fig6.yaml", "fuzz_wall",
                                            ["real_time_factor", "seconds_per_c_over_g", "status_rate", "restitution",
                                             "Lambda"], ("Lambda", 1e-6))):
            env = dict(os.environ, ROS_NAMESPACE=ns)
            node = subprocess.Popen([os.path.join(self.bin, "simulator"), "_scene:=" + os.path.join(SCENES, scene),
                                     "_duration:=1e9", "_real_time_factor:=1000"], env=env,
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            statuses = []
            sub = rospy.Subscriber("/%s/status" % ns, SimStatus, lambda m: statuses.append(time.time()))
            try:
                client = dynamic_reconfigure.client.Client("/%s/simulator/knobs" % ns, timeout=60)
                for k in range(CASES["knobs"] // 2):
                    key, value = rng.choice(knobs), rng.choice(values)
                    before = client.get_configuration(timeout=HANG_SECONDS)[key]
                    answer = []
                    t = threading.Thread(target=lambda: answer.append(client.update_configuration({key: value})))
                    t.daemon = True
                    t.start()
                    t.join(HANG_SECONDS)
                    case = "%s %s = %r" % (ns, key, value)
                    if not answer:
                        self.record("knobs", "hangs" if node.poll() is None else "crashes", case)
                        break
                    time.sleep(0.3)
                    now = answer[0][key]
                    fresh = [s for s in statuses if s > time.time() - 0.25]
                    if node.poll() is not None:
                        self.record("knobs", "crashes", case + ": the node died")
                        break
                    if not fresh:
                        self.record("knobs", "hangs", case + ": /status stopped")
                    elif math.isnan(now) or (key in allowed and not allowed[key](now)):
                        self.record("knobs", "data lost", "%s: %r in force" % (case, now))
                    elif abs(now - value) <= 1e-12 * abs(value):  # Gamma goes through the amplitude and back
                        self.record("knobs", "ran", None)
                    elif now == before:
                        self.record("knobs", "clear errors", None)
                    else:
                        self.record("knobs", "data lost", "%s: neither the new nor the old value (%r)" % (case, now))
                if node.poll() is None:
                    t = threading.Thread(target=lambda: client.update_configuration({stiffest[0]: stiffest[1]}))
                    t.daemon = True
                    t.start()
                    t.join(HANG_SECONDS)
                    time.sleep(1.0)
            finally:
                sub.unregister()
                t0 = time.time()
                node.send_signal(signal.SIGINT)
                try:
                    node.wait(timeout=HANG_SECONDS)
                    took = time.time() - t0
                    if took > STOP_SECONDS:
                        self.record("knobs", "hangs", "%s: SIGINT took %.1f s after %s = %g" % (ns, took, *stiffest))
                except subprocess.TimeoutExpired:
                    node.kill()
                    self.record("knobs", "hangs", "%s: SIGINT did not end the node after %s = %g" % (ns, *stiffest))
        self.assertFalse([f for f in self.failures if f[0] == "knobs"], self.failures)

    # ---- kill -9 of a recording, rosbag reindex, analyse -----------------------------------
    def test_killed_recordings(self):
        rng = random.Random(self.rng.random())
        analysed = 0  # recordings that had a bag to reindex: the cases are no cases without one
        for k in range(CASES["kills"]):
            bag = os.path.join(self.tmp, "killed%d.bag" % k)
            p = subprocess.Popen([self.simulate(), os.path.join(SCENES, rng.choice(["vibrated_1d_fig3.yaml",
                                                                                    "thermal_2d_fig6.yaml"])),
                                  "--duration", "1e7", "--samples-per-message", rng.choice(["512", "4096"]),
                                  "--bag", bag], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            time.sleep(0.5 + 2.5 * rng.random())
            p.send_signal(signal.SIGKILL)
            p.wait(timeout=30)
            if not os.path.exists(bag):  # killed before its bag was opened: nothing to lose
                self.record("killed recordings", "ran", None)
                continue
            analysed += 1
            r = run(["rosbag", "reindex", bag], timeout=120)
            if r is None or r[0] != 0:
                self.record("killed recordings", "crashes" if r else "hangs", "reindex of %s: %r" % (bag, r))
                continue
            r = run([self.analyze_bag(), bag, "--json"], shell_prefix="ulimit -v 3000000; ")
            outcome, detail = judge("killed recording %d" % k, r, "analyze_bag", clean_codes=(0, 3))
            if outcome == "ran":
                result = json.loads(r[1])
                if result["gaps"] != 0 or result["samples"] == 0:
                    outcome, detail = "data lost", "killed recording %d: %r" % (k, {x: result[x] for x in
                                                                                  ("gaps", "samples")})
            elif outcome == "clear errors" and "no /telemetry/com" not in (r[2] if r else ""):
                outcome, detail = "data lost", "killed recording %d refused: %s" % (k, r[2][-300:])
            self.record("killed recordings", outcome, detail)
        self.assertGreater(analysed, 0, "no killed recording left a bag")
        self.assertFalse([f for f in self.failures if f[0] == "killed recordings"], self.failures)


    # ---- two producers on one topic set, replica counts that differ -------------------------
    def test_mixed_producers(self):
        # Each case is refused loudly (the summary says why) or it is data lost; the analyzer
        # must end within STOP_SECONDS of SIGINT.
        rng = random.Random(self.rng.random())
        scene_file = os.path.join(SCENES, "vibrated_1d_fig3.yaml")
        for k in range(CASES["mixed"]):
            ns = "fuzz_mixed%d" % k
            env = dict(os.environ, ROS_NAMESPACE=ns)
            out = os.path.join(self.tmp, ns + ".json")
            two = k % 2 == 0
            produced, analysed = (1, 1) if two else rng.choice([(1, 2), (1, 3), (2, 1), (3, 1), (3, 2), (2, 3)])
            sims = [subprocess.Popen([os.path.join(self.bin, "simulator"), "__name:=sim%d" % j, "_scene:=" + scene_file,
                                      "_duration:=1e9", "_real_time_factor:=2000", "_replicas:=%d" % produced,
                                      "_seed:=%d" % rng.randrange(1, 2 ** 31)], env=env,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for j in range(2 if two else 1)]
            node = subprocess.Popen([os.path.join(self.bin, "analyzer"), "_replicas:=%d" % analysed,
                                     "_summary_file:=" + out], env=env, stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, text=True)
            case = "%s: %s" % (ns, "two simulators" if two else "%d replicas streamed, %d analysed" % (produced,
                                                                                                     analysed))
            # Two producers or extra replicas are seen at the first analysis; missing replicas
            # after the analyzer's 10-s wait.
            time.sleep(13.0 if analysed > produced else 5.0)
            alive = node.poll() is None
            t0 = time.time()
            node.send_signal(signal.SIGINT)
            try:
                log = node.communicate(timeout=HANG_SECONDS)[0]
                stopped = time.time() - t0
            except subprocess.TimeoutExpired:
                node.kill()
                log, stopped = node.communicate()[0], None
            for p in sims:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=HANG_SECONDS)
                except subprocess.TimeoutExpired:
                    p.kill()
            result = json.load(open(out)) if os.path.exists(out) else {}
            said = result.get("message", "")
            if stopped is None or stopped > STOP_SECONDS:
                self.record("mixed producers", "hangs", "%s: SIGINT ended the analyzer after %s s" % (case, stopped))
            elif not alive or node.returncode != 0:
                self.record("mixed producers", "crashes", case + ": " + log[-1500:])
            elif result.get("refused") and not result.get("ok") and (
                    "publishers on" in said or "replicas missing" in said or "the simulator runs" in said):
                self.record("mixed producers", "clear errors", None)
            else:
                self.record("mixed producers", "data lost", "%s: %r / %s" % (case, said, log[-800:]))
        self.assertFalse([f for f in self.failures if f[0] == "mixed producers"], self.failures)


if __name__ == "__main__":
    rospy.init_node("test_fuzz")
    rostest.rosrun("granular_langevin", "fuzz", Fuzz)

"""What a person watching a run sees, as pictures: the real rqt_plot (the rqt source trees of the
shared tools, through test/ros/rqt_plot_check.py) on the fits and on /status/Z of the default
launch, the analyzer's spectrogram image, and the console with its pause, resume, reset and new
physics lines. scripts/watch_screenshots runs it."""
import json
import os
import subprocess
import sys
import tempfile
import time

from .tool_paths import REPO

RQT_TREES = ["python_qt_binding/src", "qt_gui_core/qt_gui/src", "qt_gui_core/qt_gui_py_common/src", "rqt/rqt_gui/src",
             "rqt/rqt_gui_py/src", "rqt/rqt_py_common/src", "rqt_plot/src"]
RQT_PACKAGES = ["python_qt_binding", "qt_gui_core/qt_gui", "qt_gui_core/qt_gui_py_common", "rqt/rqt_gui",
                "rqt/rqt_gui_py", "rqt/rqt_py_common", "rqt_plot"]


def rqt_env(rqt):
    """The environment in which the rqt source trees under `rqt` import, headless."""
    env = dict(os.environ)
    src = os.path.join(rqt, "src")
    env["PYTHONPATH"] = ":".join([os.path.join(src, t) for t in RQT_TREES] + [env.get("PYTHONPATH", "")])
    env["ROS_PACKAGE_PATH"] = ":".join([os.path.join(src, p) for p in RQT_PACKAGES] + [env.get("ROS_PACKAGE_PATH", "")])
    env["QT_QPA_PLATFORM"] = "offscreen"
    state = tempfile.mkdtemp(prefix="gl_rqt_")
    env["XDG_CONFIG_HOME"], env["XDG_RUNTIME_DIR"] = state + "/config", state + "/xdg"
    os.makedirs(env["XDG_RUNTIME_DIR"], mode=0o700)
    return env


def rqt_plot(rqt, seconds, paths, png, x_width):
    """Start the real rqt_plot widgets on `paths`, the x range set to `x_width` time units as the
    manual says; they save `png` after `seconds`."""
    check = os.path.join(REPO, "test", "ros", "rqt_plot_check.py")
    return subprocess.Popen(["/usr/bin/python3", check, "--seconds", str(seconds), "--x-width", str(x_width),
                             "--png", png] + paths,
                            env=rqt_env(rqt), stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)


def live_plot(rqt, seconds, paths, png, minutes=1.0):
    """rqt_gui on the perspective live_plot writes for `paths` (x range `minutes` wall minutes of
    the stream), as `roslaunch ... plot:=true` opens it; it saves `png` after `seconds`."""
    made = subprocess.run(["rosrun", "granular_langevin", "live_plot", "--print", "--minutes", str(minutes)] + paths,
                          stdout=subprocess.PIPE, text=True, check=True)
    perspective = json.loads(made.stdout.splitlines()[-1])["perspective"]
    check = os.path.join(REPO, "test", "ros", "rqt_plot_check.py")
    return subprocess.Popen(["/usr/bin/python3", check, "--seconds", str(seconds), "--perspective", perspective,
                             "--png", png], env=rqt_env(rqt), stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)


def save_image(topic, png, timeout=30.0):
    """The next sensor_msgs/Image on `topic` as a PNG, scaled up 2x for the page."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy
    import rospy
    from sensor_msgs.msg import Image
    msg = rospy.wait_for_message(topic, Image, timeout=timeout)
    rgb = numpy.frombuffer(bytes(msg.data), dtype=numpy.uint8).reshape(msg.height, msg.width, 3)
    plt.imsave(png, numpy.kron(rgb, numpy.ones((2, 2, 1), dtype=numpy.uint8)))


def console_png(lines, png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(13, 0.2 * len(lines) + 0.4))
    fig.text(0.01, 0.98, "\n".join(lines), family="monospace", fontsize=8, va="top")
    fig.savefig(png, dpi=100)


def main(out, rqt):
    import rospy
    from std_srvs.srv import Trigger
    os.makedirs(out, exist_ok=True)
    log = tempfile.NamedTemporaryFile("w+", suffix=".log", delete=False)
    launch = subprocess.Popen(["roslaunch", "granular_langevin", "vibrated_1d.launch", "duration:=1e7"],
                              stdout=log, stderr=subprocess.STDOUT)
    try:
        rospy.init_node("watch_screenshots", anonymous=True)
        # rqt_plot resolves its topics when it starts: once the analyzer has the scene.
        from granular_langevin.msg import FitProgress, SimStatus
        rospy.wait_for_message("/analyzer/progress", FitProgress, timeout=60)
        rtf = rospy.wait_for_message("/status", SimStatus, timeout=30).achieved_real_time_factor
        # The fits as plot:=true shows them; /status/Z with the x range set by hand to 20 s.
        fits = live_plot(rqt, 70, ["/analyzer/fit/mu_hat", "/analyzer/fit/omega_hat", "/analyzer/plate_fit/sigma_hat"],
                         os.path.join(out, "rqt_plot_fits.png"))
        com = rqt_plot(rqt, 30, ["/status/Z"], os.path.join(out, "rqt_plot_status_z.png"), 20.0 * rtf)
        print(com.communicate()[0].strip().splitlines()[-1])
        print(fits.communicate()[0].strip().splitlines()[-1])
        save_image("/analyzer/spectrogram", os.path.join(out, "spectrogram.png"))
        for service in ("pause", "resume", "reset"):  # each a console line on both nodes
            rospy.ServiceProxy("/simulator/" + service, Trigger)()
            time.sleep(3)
        import dynamic_reconfigure.client
        dynamic_reconfigure.client.Client("/simulator/knobs", timeout=30).update_configuration({"restitution": 0.98})
        time.sleep(8)
    finally:
        launch.send_signal(2)
        launch.wait(timeout=60)
    log.seek(0)
    lines = [l for l in log.read().splitlines() if ("simulator: " in l or "analyzer: " in l) and "done: {" not in l]
    clean = []
    for l in lines:
        l = l.replace("\x1b[0m", "").replace("\x1b[33m", "").replace("\x1b[31m", "")
        head, _, text = l.partition("]: ")
        clean.append(("WARN " if "WARN" in head else "ERROR " if "ERROR" in head else "") + text[:170])
    console_png(clean[-26:], os.path.join(out, "watch_console.png"))
    print("pictures in " + out)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])

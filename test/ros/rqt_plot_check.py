#!/usr/bin/python3
"""rqt_plot_check [--seconds S] [--x-width W] [--png OUT] FIELD_PATH...: the real rqt_plot's
widgets (rqt_plot.plot_widget.PlotWidget over a DataPlot, set up as its Plot plugin sets them up)
on live topics for S wall seconds, then one JSON line: per curve its points, finite or not, and
whether its newest value is inside the view, and its points in the x window; the view's limits.
--x-width W sets the x range to W time units once data come (what a user does in the toolbar's
axis dialog: the stock window is a few time units wide, and autoscroll keeps the width set).
rqt_plot_check --perspective F [--seconds S] [--png OUT]: instead the whole rqt_gui on the
perspective F, as live_plot starts it, and the same verdict on the plot it shows.
Needs the rqt source trees on PYTHONPATH (shared tools' env.sh) and a master; run by the
watch rostest and scripts/watch_screenshots."""
import argparse
import json
import math
import os
import sys

import rospy
from python_qt_binding.QtCore import QTimer
from python_qt_binding.QtWidgets import QApplication
from rqt_plot.data_plot import DataPlot
from rqt_plot.plot_widget import PlotWidget


def verdict(plot, png_widget, png):
    """What the plot shows: its limits, and per curve its points, in the window and in view."""
    ylim, xlim = [float(v) for v in plot.get_ylim()], [float(v) for v in plot.get_xlim()]
    curves = {}
    for cid, c in plot._curves.items():
        ys = [float(y) for y in c["y"]]
        last = ys[-1] if ys else float("nan")
        xs = [float(x) for x in c["x"]]
        curves[cid] = {"points": len(ys), "finite": all(math.isfinite(y) for y in ys),
                       "last": last if math.isfinite(last) else None,
                       "in_window": sum(1 for x in xs if xlim[0] <= x <= xlim[1]),
                       "inside": bool(ys) and math.isfinite(last) and ylim[0] <= last <= ylim[1]}
    if png:
        png_widget.grab().save(png)
    return {"ylim": ylim, "xlim": xlim, "curves": curves}


def run_perspective(a):
    """rqt_gui on the perspective, exactly as live_plot starts it; the verdict after S seconds."""
    from python_qt_binding.QtWidgets import QMainWindow
    from rqt_gui.main import Main

    class Checked(Main):
        def create_application(self, argv):
            app = super(Checked, self).create_application(argv)

            def finish():
                plots = [w for w in app.allWidgets() if isinstance(w, DataPlot)]
                windows = [w for w in app.topLevelWidgets() if isinstance(w, QMainWindow) and w.isVisible()]
                if plots and windows:
                    windows[0].resize(1200, 700)
                    print(json.dumps(verdict(plots[0], windows[0], a.png)), flush=True)
                else:
                    print(json.dumps({"error": "no rqt_plot in the perspective"}), flush=True)
                for w in windows:
                    w.close()
                QTimer.singleShot(2000, app.quit)
            QTimer.singleShot(int(a.seconds * 1000), finish)
            return app
    return Checked(filename=os.path.abspath(__file__)).main([sys.argv[0], "--perspective-file", a.perspective])


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--x-width", type=float, default=0.0)
    p.add_argument("--png", default="")
    p.add_argument("--perspective", default="")
    p.add_argument("paths", nargs="*")
    a = p.parse_args(rospy.myargv()[1:])
    if a.perspective:
        return run_perspective(a)
    app = QApplication(sys.argv)
    rospy.init_node("rqt_plot_check", anonymous=True, disable_signals=True)
    widget = PlotWidget(initial_topics=a.paths)
    plot = DataPlot(widget)
    # Exactly as rqt_plot.plot.Plot sets it up: no x autoscale, autoscroll over a fixed width.
    plot.set_autoscale(x=False)
    plot.set_autoscale(y=DataPlot.SCALE_EXTEND | DataPlot.SCALE_VISIBLE)
    plot.set_xlim([0, 10.0])
    widget.switch_data_plot_widget(plot)
    widget.resize(1200, 700)
    widget.show()
    first = {}

    def widen():
        xs = [c["x"] for c in plot._curves.values() if len(c["x"])]
        if a.x_width > 0 and xs and "done" not in first:
            lo = min(float(x[0]) for x in xs)
            plot.set_xlim([lo, lo + a.x_width])
            first["done"] = True
    timer = QTimer()
    timer.timeout.connect(widen)
    timer.start(200)

    def finish():
        print(json.dumps(verdict(plot, widget, a.png)), flush=True)
        app.quit()
    QTimer.singleShot(int(a.seconds * 1000), finish)
    app.exec_()


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""One table row of docs/stability.md from a `simulate --json` result and its stderr.

Usage: stability_rows.py stiff|long NAME RESULT.json STDERR.txt   (scripts/stability_report calls it)"""
import json
import sys


def stiff_row(name, j, err):
    """The stiff and extreme cases: how the run ended, the round-off watch and the audit."""
    outcome = "flagged collapse" if j["collapsed"] else ("completed" if j["stop_reason"] == "max_events" else j["stop_reason"])
    if "nearly jammed" in err:  # simulate's stderr line (docs/cli.md)
        outcome += " (nearly jammed)"
    if j["events"] == 0:  # stopped before its first event: only the initial state was seen
        return (f"| {name} | {outcome} (max height {j['max_height']:.2g}) | 0 | {j['end_time']:.3g} | — | — | "
                f"{j['position_resolution']:.1e} | — | — |")
    return (f"| {name} | {outcome} | {j['events']} | {j['end_time']:.3g} | {1 - j['min_separation']:.2e} | "
            f"{j['min_wall_clearance']:.2e} | {j['position_resolution']:.1e} | {j['energy_residual']:.1e} | "
            f"{j['events_per_wall_second'] / 1e6:.2f} |")


def long_row(name, j, err):
    """The long runs: estimates with their errors, to set beside the short run's."""
    return (f"| {name} | {j['events']:.3g} | {j['end_time']:.3g} | {j['E_K']:.6g} ± {j['E_K_err']:.2g} | "
            f"{j['Z_mean']:.6g} ± {j['Z_mean_err']:.2g} | {1 - j['min_separation']:.2e} | "
            f"{j['energy_residual']:.1e} | {j['events_per_wall_second'] / 1e6:.2f} |")


def main(kind, name, path, err_path):
    err = open(err_path).read()
    columns = {"stiff": 9, "long": 8}[kind]
    try:
        j = json.load(open(path))
    except ValueError:  # simulate refused the case or failed: its own message
        print(f"| {name} | error: {err.strip()} |" + " |" * (columns - 2))
        return
    print((stiff_row if kind == "stiff" else long_row)(name, j, err))


if __name__ == "__main__":
    main(*sys.argv[1:5])

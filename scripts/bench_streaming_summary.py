#!/usr/bin/python3
"""The table scripts/bench_streaming prints from its runs' JSON: events per wall second of each way
of running the Fig. 3 scene (medians over the rounds, and each run against the batch run of its
own round), the engine thread's CPU share and preemptions, and the analyzer's own CPU.

Usage: bench_streaming_summary.py DIR RUNS   (DIR holds batch1.json ... analysis<RUNS>.json)"""
import json
import statistics
import sys

tmp, runs = sys.argv[1], int(sys.argv[2])

def values(kind, key):
    return [json.load(open(f"{tmp}/{kind}{i}.json")).get(key, float("nan")) for i in range(1, runs + 1)]
def med(kind, key):
    return statistics.median(values(kind, key))
def round_ratios(kind):  # each run against the batch run of its own round (drift cancels)
    return [v / b for v, b in zip(values(kind, "events_per_wall_second"), values("batch", "events_per_wall_second"))]
batch = med("batch", "events_per_wall_second")
# The engine thread's share of the wall time on its CPU, and how often it was preempted
# (getrusage of the engine's thread): time waiting for the CPU versus running slower on it.
usage = lambda kind: (f"engine on CPU {med(kind, 'engine_cpu_share'):.3f}, "
                      f"{med(kind, 'engine_preemptions_per_second'):5.0f} preemptions/s")
print(f"{'simulate --json (engine + exact integrals):':43s} {batch / 1e6:6.2f} M events/s               {usage('batch')}")
for kind, label in (("bag", "simulate --bag (stream + bag writing)"), ("alone", "node, no subscriber"),
                    ("record", "node recording its bag"), ("node", "node + analyzer subscribed"),
                    ("busy", "simulate --json beside a busy loop")):
    v = med(kind, "events_per_wall_second")
    r = round_ratios(kind)
    print(f"{label + ':':43s} {v / 1e6:6.2f} M events/s  ({v / batch:.2f} of batch)  {usage(kind)}; "
          f"per round {' '.join(f'{x:.2f}' for x in r)}, median {statistics.median(r):.3f}")
# The analyzer's own CPU while the data came (its summary's analyzer_usage): what it leaves
# of the engine's neighbour core on two CPUs.
usages = [json.load(open(f"{tmp}/analysis{i}.json"))["analyzer_usage"] for i in range(1, runs + 1)]
def cores(key):
    return statistics.median(u[key] / u["data_wall_seconds"] for u in usages)
print(f"analyzer while the data came: {cores('process_cpu_seconds'):.2f} cores (storing telemetry "
      f"{cores('ingest_cpu_seconds'):.2f}, socket reads {cores('receive_cpu_seconds'):.2f}, "
      f"rolling analyses {cores('analysis_cpu_seconds'):.2f}; medians)")

"""The run store: one JSON per run (a figure re-renders without re-running, an interrupted sweep
resumes), bags for spectrum replicas, runs through `simulate` and merges through `analyze_bag`."""
import concurrent.futures as cf
import hashlib
import json
import os
import subprocess

import yaml

from granular_scripts.grids import SPECTRUM_FIGURES
from granular_scripts.tool_paths import REPO, SCRIPTS, find_tool


BIN_DIR = None  # --bin: where simulate and analyze_bag are (else the sourced ROS environment's)


STORED_ONLY = False  # --stored: render from the runs already in the store, run nothing


def configure(bin_dir=None, stored_only=False):
    """The command line's --bin and --stored."""
    global BIN_DIR, STORED_ONLY
    BIN_DIR, STORED_ONLY = bin_dir, stored_only


def tool(name):
    return find_tool(name, BIN_DIR)


def run_key(scene):
    return hashlib.sha1(json.dumps(scene, sort_keys=True).encode()).hexdigest()[:16]


def describe(scene):
    b = scene["boundary"]
    return "N=%s r=%s%s%s" % (scene["N"], scene["restitution"], " Gamma=%s" % b["Gamma"] if "Gamma" in b else "",
                              " seed %s" % scene["seed"] if "seed" in scene else "")


def run(scene, store, tag="", extra=()):
    """One run, stored as JSON next to its scene; a stored run is not run again. tag names a
    kind of run (a bag, a profile) of the same scene; extra are simulate's flags for it. With
    --stored, a run not in the store is None (and named), not run."""
    path = os.path.join(store, run_key(scene) + tag + ".json")
    if os.path.exists(path):
        return json.load(open(path))
    if STORED_ONLY:
        print("  not in the store yet: " + describe(scene))
        return None
    yml = os.path.join(store, run_key(scene) + ".yaml")
    with open(yml, "w") as f:
        yaml.safe_dump(scene, f, sort_keys=False)
    r = subprocess.run([tool("simulate"), yml, "--json"] + list(extra), stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        raise RuntimeError("simulate %s: %s" % (yml, r.stderr.strip()))
    res = json.loads(r.stdout)
    res["scene"] = scene
    with open(path + ".part", "w") as f:
        json.dump(res, f)
    os.replace(path + ".part", path)  # a run is stored whole or not at all
    return res


def replica_bags(point, store):
    """The bags simulate --replicas R --bag OUT.bag writes: OUT_r0.bag ... OUT_r<R-1>.bag."""
    stem = os.path.join(store, "%s_replicas%d" % (run_key(point["scene"]), point["replicas"]))
    return stem + ".bag", [stem + "_r%d.bag" % k for k in range(point["replicas"])]


def run_replicas(point, store, threads=1):
    """A spectrum point's replicas in one process on `threads` threads, a bag each (the JSON,
    with every replica's summary, marks them complete)."""
    out, _ = replica_bags(point, store)
    return run(point["scene"], store, "_replicas%d" % point["replicas"],
               ["--replicas", str(point["replicas"]), "--threads", str(threads), "--bag", out])


def run_profile(scene, store):
    return run(scene, store, "_profile", ["--profile", "0.5"])


def run_task(figure, scene, store):
    if figure in SPECTRUM_FIGURES:  # a Slurm task with a core per replica
        return run_replicas(scene, store, int(os.environ.get("SLURM_CPUS_PER_TASK", scene["replicas"])))
    if figure == "10":
        return run_profile(scene, store)
    return run(scene, store)


def merged_spectra(points, store, jobs):
    """Runs every point's replicas (one process each, its replicas on as many of the `jobs` cores
    as it has replicas), then merges them with analyze_bag (periodograms averaged, moments
    pooled); one JSON per point, re-made only when its set of replicas changes."""
    os.makedirs(store, exist_ok=True)
    threads = max(1, min(jobs, max(p["replicas"] for p in points)))
    with cf.ThreadPoolExecutor(max_workers=max(1, jobs // threads)) as pool:
        runs = list(pool.map(lambda p: run_replicas(p, store, threads), points))
    out = []
    for point, r in zip(points, runs):
        if r is None:  # --stored: not run yet
            continue
        base = dict(point["scene"])
        base.pop("seed")
        parts = r.get("replica_summaries", [r])
        _, bags = replica_bags(point, store)
        kept = [k for k, p in enumerate(parts) if not p.get("collapsed")]
        for k, p in enumerate(parts):
            if p.get("collapsed"):
                print("  replica excluded (inelastic collapse): " + describe(dict(base, seed=p["seed"])))
        if not kept:
            continue
        seeds = [parts[k]["seed"] for k in kept]
        js = os.path.join(store, "%s_merged_%s.json" % (run_key(base), "-".join(map(str, seeds))))
        if not os.path.exists(js):
            r = subprocess.run([tool("analyze_bag")] + [bags[k] for k in kept] +
                               ["--json", "--spectrum"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            if r.returncode not in (0, 3):  # 3: analysed, but the fit did not converge
                raise RuntimeError("analyze_bag %s: %s" % (run_key(base), r.stderr.strip()))
            with open(js + ".part", "w") as f:
                f.write(r.stdout)
            os.replace(js + ".part", js)
        res = json.load(open(js))
        res["scene"] = base
        out.append(res)
    return out


def sweep(scenes, store, jobs, runner=run):
    os.makedirs(store, exist_ok=True)
    with cf.ThreadPoolExecutor(max_workers=jobs) as pool:
        results = [r for r in pool.map(lambda s: runner(s, store), scenes) if r is not None]
    kept = [r for r in results if not r["collapsed"]]
    dropped = [r for r in results if r["collapsed"]]
    for r in dropped:
        print("  excluded (inelastic collapse): " + describe(r["scene"]))
    return kept, dropped


def fig3(store, out, quick):
    scene = os.path.join(REPO, "config", "scenes", "vibrated_1d_fig3.yaml")
    bag = os.path.join(store, "fig3_%s.bag" % ("quick" if quick else "full"))
    js = bag[:-4] + ".json"
    if not os.path.exists(js) and STORED_ONLY:
        print("  not in the store yet: the Fig. 3 run")
        return
    if not os.path.exists(js):
        os.makedirs(store, exist_ok=True)
        subprocess.run([tool("simulate"), scene, "--duration", "2e5" if quick else "2e6",
                        "--bag", bag], check=True, stdout=subprocess.DEVNULL)
        r = subprocess.run([tool("analyze_bag"), bag, "--json", "--spectrum"], check=True,
                           stdout=subprocess.PIPE, text=True)
        open(js, "w").write(r.stdout)
        os.remove(bag)  # the analysis is kept; the bag is large
    if out is None:
        return
    subprocess.run([os.path.join(SCRIPTS, "plot_spectrum"), js, "-o", out], check=True,
                   stdout=subprocess.DEVNULL)

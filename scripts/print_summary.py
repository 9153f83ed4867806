"""Print the headline numbers of a `simulate --json` result read from standard input."""
import json
import sys

r = json.load(sys.stdin)
keys = ("N", "restitution", "Gamma", "sim_time", "events", "events_per_wall_second", "E_K", "c",
        "Z_mean", "Z_var", "K_CM", "zeta", "theta", "P_b", "P_b_scaled", "omega_hat",
        "A0_omega_over_c", "energy_residual", "min_separation", "collapsed")
for k in keys:
    if k not in r:
        continue
    err = r.get(k + "_err")
    print(f"{k:>28}: {r[k]}" + (f"  +- {err:.3g}" if isinstance(err, float) else ""))
if r.get("zeta") and r.get("omega_hat"):
    print(f"{'sigma_hat = zeta omega_hat':>28}: {r['zeta'] * r['omega_hat']:.4f}   (paper: 1.5)")
if r.get("P_b_scaled") and r.get("A0_omega_over_c"):
    s = 2 * r["P_b_scaled"] / r["A0_omega_over_c"]
    print(f"{'sigma_hat from P_b':>28}: {s:.4f}   (paper: 1.5)")
if "K_CM" in r and "E_K" in r:
    print(f"{'K_CM / E_K':>28}: {r['K_CM'] / r['E_K']:.4f}")

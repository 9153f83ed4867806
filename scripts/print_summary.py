"""Print the headline numbers of a granular_langevin JSON result (simulate --json, the
simulator's summary, or an analysis from the analyzer / analyze_bag), read from the files given
or from standard input, each value with its standard error where there is one.
`print_summary.py --same LIVE.json OFFLINE.json` says whether two analyses agree (exit 1 if not)."""
import json
import sys

KEYS = ("N", "restitution", "Gamma", "samples", "sim_time", "sim_time_c_over_g", "events",
        "events_per_wall_second", "achieved_real_time_factor", "gaps", "E_K", "c", "Z_mean", "Z_var", "K_CM",
        "zeta", "theta", "P_b", "P_b_scaled", "sigma_hat", "sigma_hat_P_b", "drive_omega_hat",
        "A0_omega_over_c", "mu_hat", "omega_hat", "amplitude", "fdr_ratio", "gof_chi2_per_dof",
        "mu_hat_fdt", "K_CM_over_E_K", "K_CM_over_E_K_model", "K_CM_over_kT_half", "K_CM_over_Kz",
        "lambda", "energy_residual", "min_separation", "collapsed")
PAPER = {"sigma_hat": "paper: 1.5", "sigma_hat_P_b": "paper: 1.5", "mu_hat": "paper: 2.0",
         "omega_hat": "paper: 1.5 (fitted Omega-hat)", "lambda": "lambda_c = 1.06569",
         "gof_chi2_per_dof": "~1 if the Langevin model describes the band"}


def show(r, title):
    print("== " + title)
    for k in KEYS:
        if k not in r:
            continue
        err = r.get(k + "_err")
        line = f"{k:>24}: {r[k]}" + (f"  +- {err:.3g}" if isinstance(err, float) else "")
        if k in PAPER:
            line += "   (" + PAPER[k] + ")"
        print(line)
    for f in r.get("fits", [])[1:]:
        print(f"{'band %g-%g' % tuple(f['band']):>24}: mu_hat {f['mu_hat']:.4f} +- {f['mu_hat_err']:.2g}, "
              f"omega_hat {f['omega_hat']:.4f} +- {f['omega_hat_err']:.2g}, "
              f"gof {f.get('gof_chi2_per_dof')}")


SAME = ("samples", "mu_hat", "omega_hat", "zeta", "P_b", "E_K")

if len(sys.argv) == 4 and sys.argv[1] == "--same":
    live, offline = (json.load(open(p)) for p in sys.argv[2:4])
    same = all(live.get(k) == offline.get(k) for k in SAME)
    print("== analyze_bag on the recorded bag equals the live analyzer: %s" % ("yes" if same else "NO"))
    sys.exit(0 if same else 1)
elif len(sys.argv) > 1:
    for path in sys.argv[1:]:
        with open(path) as f:
            show(json.load(f), path)
else:
    show(json.load(sys.stdin), "result")

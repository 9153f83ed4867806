"""The figures as labelled PNGs with the paper's curves, and their plotted values as JSON."""
import json
import math

import matplotlib
import numpy as np
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


SIGMA_HAT = 1.5


def lambda_c(res):
    """lambda_c as the runs' own JSON gives it (simulate's constant, not a copy); None for runs
    stored by a simulate that did not report it."""
    return next((r["lambda_c"] for r in res if "lambda_c" in r), None)


def by_N(results):
    groups = {}
    for r in results:
        groups.setdefault(r["N"], []).append(r)
    return sorted(groups.items())


def save_log_log(fig, ax, out, xlabel, ylabel, title):
    """Log-log axes with their labels, title and legend, written to `out`."""
    ax.set_xscale("log"), ax.set_yscale("log")
    ax.set_xlabel(xlabel), ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout(), fig.savefig(out, dpi=110)


def fig1(res, out):
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for N, rs in by_N(res):
        ax.errorbar([r["drive_omega_hat"] for r in rs], [r["zeta"] for r in rs], yerr=[r["zeta_err"] for r in rs],
                    fmt="o", ms=3, label="N = %d" % N)
    w = sorted(r["drive_omega_hat"] for r in res)
    ax.plot(w, [SIGMA_HAT / x for x in w], "k--", label="paper: $\\hat\\sigma/\\hat\\omega$, $\\hat\\sigma$ = 1.5")
    save_log_log(fig, ax, out, "$\\hat\\omega = \\omega c/g$", "$\\zeta$", "Fig. 1: COM response amplitude (lock-in)")


def fig2(res, out):
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for N, rs in by_N(res):
        ax.errorbar([1 / r["A0_omega_over_c"] for r in rs], [r["P_b_scaled"] for r in rs],
                    yerr=[r["P_b_scaled_err"] for r in rs], fmt="o", ms=3, label="N = %d" % N)
    x = sorted(1 / r["A0_omega_over_c"] for r in res)
    ax.plot(x, [SIGMA_HAT / 2 / v for v in x], "k--", label="paper: $(\\hat\\sigma/2)(A_0\\omega/c)$, $\\hat\\sigma$ = 1.5")
    save_log_log(fig, ax, out, "$c / A_0\\omega$", "$P_b / (M g A_0 \\omega)$", "Fig. 2: power injected by the plate")


def fig5(res, out):
    """K_CM / E_K against E_K in units of m g A0 (docs/physics.md §1: the paper's "E_K << 10"
    has these units), Gamma from 10 to 2560, with Eq. (kcm) for sigma-hat = 1.5 (the paper's
    line) and Eq. (kcm) from each run's measured zeta."""
    fig, ax = plt.subplots(figsize=(6, 4.5))
    groups = {}
    for r in res:
        groups.setdefault(r["restitution"], []).append(r)
    e_hat = lambda r: r["E_K"] / r["Gamma"]  # noqa: E731  (m = g = 1, A0 = Gamma)
    for rr, rs in sorted(groups.items()):
        rs.sort(key=e_hat)
        x = [e_hat(r) for r in rs]
        ratio = [r["K_CM"] / r["E_K"] for r in rs]
        err = [q * math.hypot(r["K_CM_err"] / r["K_CM"], r["E_K_err"] / r["E_K"]) for q, r in zip(ratio, rs)]
        ax.errorbar(x, ratio, yerr=err, fmt="o", ms=4, label="r = %g (measured)" % rr)
        # Eq. (kcm), zeta form: 1 + N m (A0 zeta omega)^2 / (4 E_K), A0 = Gamma, omega = m = 1
        ax.plot(x, [1 + 100 * (r["Gamma"] * r["zeta"]) ** 2 / (4 * r["E_K"]) for r in rs], "x",
                label="r = %g, Eq. (kcm) from measured $\\zeta$" % rr)
    xs = sorted(e_hat(r) for r in res)
    if xs:
        grid = [xs[0] * (xs[-1] / xs[0]) ** (k / 60) for k in range(61)]
        ax.plot(grid, [1 + 100 / 8 * (SIGMA_HAT / x) ** 2 for x in grid], "k-", lw=1,
                label="paper: Eq. (kcm), $\\hat\\sigma$ = 1.5")
    ax.set_xscale("log")
    ax.set_xlabel("$\\bar E_K / (m g A_0)$"), ax.set_ylabel("$\\bar K_{CM} / \\bar E_K$")
    ax.set_title("Fig. 5: N = 100, $\\Gamma$ = 10 to 2560", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout(), fig.savefig(out, dpi=110)


def fig8_9(res, out, figure):
    """Fig. 8: K_CM / (kT/2) against kT/2 (kT = E_K in 2D, units m g d), with the paper's guide
    of slope -1.07; Fig. 9: the same against lambda, with lambda_c and the paper's slope +2.
    The guides' heights are not given in the paper: each is drawn through the point of largest
    ratio."""
    fig, ax = plt.subplots(figsize=(6, 4.5))
    xs = (lambda r: r["E_K"] / 2) if figure == "8" else (lambda r: r["lambda"])
    ratio = lambda r: r["K_CM"] / (r["E_K"] / 2)  # noqa: E731
    for N, rs in by_N(res):
        rs.sort(key=xs)
        y = [ratio(r) for r in rs]
        e = [q * math.hypot(r["K_CM_err"] / r["K_CM"], r["E_K_err"] / r["E_K"]) for q, r in zip(y, rs)]
        ax.errorbar([xs(r) for r in rs], y, yerr=e, fmt="o-", ms=3, label="N = %d" % N)
    ax.axhline(1.0, color="k", lw=0.8, ls="--", label="equipartition")
    if res:
        top = max(res, key=ratio)
        slope = -1.07 if figure == "8" else 2.0
        x0, y0 = xs(top), ratio(top)
        # from the top point towards equipartition (larger kT in Fig. 8, smaller lambda in
        # Fig. 9), ending where the power law reaches a ratio of 1
        x1 = x0 * max(y0, 1.0) ** (-1.0 / slope)
        a, b = (x0, x1) if slope < 0 else (x1, x0)
        span = [a * (b / a) ** (k / 20) for k in range(21)]
        ax.plot(span, [y0 * (x / x0) ** slope for x in span], "k-", lw=1,
                label="paper's guide: slope %+.2f" % slope)
    if figure == "9" and lambda_c(res):
        ax.axvline(lambda_c(res), color="r", lw=0.8, ls=":", label="$\\lambda_c$ = %.6g" % lambda_c(res))
    ax.set_xscale("log"), ax.set_yscale("log")
    ax.set_xlabel("$k_B T / 2$ ($m g d$)" if figure == "8" else "$\\lambda$")
    ax.set_ylabel("$\\bar K_{CM} / (k_B T / 2)$")
    ax.set_title("Fig. %s: 2D, $\\hat L$ = 10, $\\Lambda$ = 1000" % figure, fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout(), fig.savefig(out, dpi=110)


def point_label(sc):
    b = sc["boundary"]
    lab = "N = %d, r = %g" % (sc["N"], sc["restitution"])
    return lab + (", $\\Gamma$ = %g" % b["Gamma"] if "Gamma" in b else "")


def lorentzian(w, mu, om, amp):
    return [amp / ((om * om - x * x) ** 2 + (mu * x) ** 2) for x in w]


PAPER_SPECTRA = ("4", "6", "7", "11")  # the paper's figures, drawn with its curves


def fig_spectra(res, out, figure):
    """Figs. 4, 6, 7: log-binned scaled spectra I_CM / (c^5 / N g^3) of several points, merged
    over their replicas; Fig. 11: Fig. 7's spectra rescaled by 4 (c/g)^3 K_CM / M. The 3D
    analogues (3d-4, 3d-11) have no paper curve: each point's own fit in the first band is drawn."""
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    key = "power_kcm" if figure in ("11", "3d-11") else "power"
    w_all = []
    for r in sorted(res, key=lambda r: (r["scene"]["N"], -r["scene"]["restitution"])):
        sp = r["spectrum"]
        w, P = sp["w_hat"], sp[key]
        scale = [p / q if q else 0.0 for p, q in zip(P, sp["power"])]  # the rescaling of each bin
        e = [x * f for x, f in zip(sp["error"], scale)]
        w_all += w
        f0 = r["fits"][0]
        lab = "%s (%d repl.): $\\hat\\mu$ = %.2f ± %.2f, $\\hat\\Omega$ = %.2f ± %.2f" % (
            point_label(r["scene"]), r["replicas"], f0["mu_hat"], f0["mu_hat_err"], f0["omega_hat"], f0["omega_hat_err"])
        if "lambda" in r:
            lab += ", $\\lambda$ = %.2f" % r["lambda"]
        bars = ax.errorbar(w, P, yerr=e, fmt="o", ms=2.5, lw=0.7, label=lab)
        if figure not in PAPER_SPECTRA:
            band = [x for x in w if f0["band"][0] <= x <= f0["band"][1]]
            rescale = (P[len(P) // 2] / sp["power"][len(P) // 2]) if sp["power"][len(P) // 2] else 1.0
            ax.plot(band, [v * rescale for v in lorentzian(band, f0["mu_hat"], f0["omega_hat"], f0["amplitude"])],
                    "-", lw=1, color=bars[0].get_color())
    w = sorted(set(w_all))
    if figure in PAPER_SPECTRA:
        one_d = figure == "4"
        # 1D: amplitude 2 mu-hat (Eq. pscmhsc); 2D: mu-hat (Eq. pscmhsc-2d and -2d_2)
        ax.plot(w, lorentzian(w, 2.0, 1.5, (2.0 if one_d else 1.0) * 2.0), "k-", lw=1.5,
                label="paper: $\\hat\\mu$ = 2.0, $\\hat\\Omega$ = 1.5")
    if figure == "11":
        ax.plot(w, lorentzian(w, 0.6, 1.5, 0.6), "k--", lw=1.5, label="paper: $\\hat\\mu$ = 0.6, $\\hat\\Omega$ = 1.5")
    ax.set_xscale("log"), ax.set_yscale("log")
    ax.set_xlabel("$\\hat\\omega' = \\omega' c/g$")
    ax.set_ylabel("$I_{CM} / [4 (c/g)^3 \\bar K_{CM} / M]$" if key == "power_kcm" else "$I_{CM} / (c^5 / N g^3)$")
    title = {"4": "Fig. 4: 1D scaled COM spectra", "6": "Fig. 6: 2D, nearly elastic ($\\Lambda$ = 1000, $\\hat L$ = 10)",
             "7": "Fig. 7: 2D, large inelasticity ($\\Lambda$ = 1000, $\\hat L$ = 10)",
             "11": "Fig. 11: Fig. 7 rescaled by $\\bar K_{CM}$, Eq. (pscmhsc-2d_2)",
             "3d-4": "3D spheres on a plate ($\\Gamma$ = 40, $\\hat L$ = 10): scaled COM spectra, fits 0.2-8",
             "3d-11": "3D thermal wall ($\\Lambda$ = 100, $\\hat L$ = 10): spectra rescaled by $\\bar K_{CM}$, fits 0.2-8"}[figure]
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=6)
    fig.tight_layout(), fig.savefig(out, dpi=110)


def lambda_3d(scene):
    """N / L-hat^2 sqrt(1 - r^2): monolayers times the inelasticity, the 3D counterpart of the
    2D lambda (a label for the sweep, not a claimed collapse variable)."""
    return scene["N"] / scene["L_hat"] ** 2 * math.sqrt(1.0 - scene["restitution"] ** 2)


def fig3d_9(res, out):
    """3D thermal wall: K_CM / (kT/2) (kT = 2 E_K / 3) and mu-hat in both default bands against
    the 3D lambda, merged over each point's replicas."""
    fig, (top, low) = plt.subplots(2, 1, figsize=(6, 6.4), sharex=True)
    rs = sorted(res, key=lambda r: lambda_3d(r["scene"]))
    lam = [lambda_3d(r["scene"]) for r in rs]
    top.errorbar(lam, [r["K_CM_over_kT_half"] for r in rs], yerr=[r["K_CM_over_kT_half_err"] for r in rs],
                 fmt="o-", ms=3, label="N = 1000, $\\hat L$ = 10, $\\Lambda$ = 100")
    top.axhline(1.0, color="k", lw=0.8, ls="--", label="equipartition")
    top.set_yscale("log"), top.set_ylabel("$\\bar K_{CM} / (k_B T / 2)$, $k_B T = 2 E_K / 3$")
    top.legend(fontsize=7)
    for k in range(len(rs[0]["fits"]) if rs else 0):
        band = rs[0]["fits"][k]["band"]
        low.errorbar(lam, [r["fits"][k]["mu_hat"] for r in rs], yerr=[r["fits"][k]["mu_hat_err"] for r in rs],
                     fmt="o-", ms=3, label="$\\hat\\mu$, band %g-%g" % (band[0], band[1]))
    low.set_xscale("log"), low.set_xlabel("$N / \\hat L^2 \\sqrt{1 - r^2}$")
    low.set_ylabel("$\\hat\\mu$"), low.legend(fontsize=7)
    top.set_title("3D thermal wall: equipartition and friction against inelasticity", fontsize=9)
    fig.tight_layout(), fig.savefig(out, dpi=110)


def rebin(z, phi, err, k):
    """Profile bins merged k at a time (the mean of k bins; errors as independent)."""
    n = len(z) // k
    blocks = lambda x: np.asarray(x[:n * k], dtype=float).reshape(n, k)  # noqa: E731
    return (blocks(z).mean(axis=1).tolist(), blocks(phi).mean(axis=1).tolist(),
            (np.sqrt((blocks(err) ** 2).sum(axis=1)) / k).tolist())


def above_contact(p):
    """The profile's bins from z = d/2 up (no centre is lower: a bin reaching below d/2 would
    read low by the empty part), errors of unresolved bins as 0."""
    first = next(i for i, z in enumerate(p["z_hat"]) if z - p["bin_hat"] / 2 >= 0.5 - 1e-12)
    err = [e if e is not None else 0.0 for e in p["packing_fraction_err"]]
    return p["z_hat"][first:], p["packing_fraction"][first:], err[first:]


def height_quantile(p, q):
    """The height below which a fraction q of the time-averaged mass lies [d]."""
    mass = np.cumsum(p["packing_fraction"])
    at = int(np.searchsorted(mass, q * mass[-1]))  # the first bin whose running mass reaches it
    return p["z_hat"][min(at, len(mass) - 1)]


def fig10(res, out):
    """Snapshots (the last configuration) and time-averaged packing-fraction profiles, up to
    the height below which 99 % of the mass of every run lies."""
    res = sorted(res, key=lambda r: -r["restitution"])
    fig, axes = plt.subplots(1, len(res) + 1, figsize=(2.2 * len(res) + 4.5, 5.5),
                             gridspec_kw={"width_ratios": [1] * len(res) + [2.5]})
    top = max(height_quantile(r["profile"], 0.99) for r in res)
    for ax, r in zip(axes, res):
        sn = r["snapshot"]
        ax.scatter(sn["x"], sn["z"], s=2, lw=0)
        ax.set_xlim(0, r["L_hat"]), ax.set_ylim(0, top)
        ax.set_title("r = %g\n$\\lambda$ = %.2f" % (r["restitution"], r["lambda"]), fontsize=8)
        ax.set_xlabel("x / d (stretched)", fontsize=7), ax.tick_params(labelsize=6)
    axes[0].set_ylabel("z / d", fontsize=7)
    ax = axes[-1]
    for r in res:
        p = r["profile"]
        k = max(1, int(round(top / 100 / p["bin_hat"])))  # about 100 bins up to the top
        z, phi, e = rebin(*above_contact(p), k)
        line, = ax.plot(phi, z, lw=1, label="r = %g, $\\lambda$ = %.2f" % (r["restitution"], r["lambda"]))
        ax.fill_betweenx(z, [a - b for a, b in zip(phi, e)], [a + b for a, b in zip(phi, e)],
                         color=line.get_color(), alpha=0.3, lw=0)
    ax.set_ylim(0, top)
    ax.set_xlabel("packing fraction (time average)", fontsize=7), ax.tick_params(labelsize=6)
    ax.legend(fontsize=6)
    fig.suptitle("Fig. 10: N = 500, $\\Lambda$ = 1000, $\\hat L$ = 10: last configuration and mean profile; "
                 "density inversion above $\\lambda_c$%s" % (" = %.4g" % lambda_c(res) if lambda_c(res) else ""),
                 fontsize=8)
    fig.tight_layout(), fig.savefig(out, dpi=110)


def summary_points(results):
    """The values a figure shows, per (N, r, Gamma), for reference files and comparisons."""
    pts = []
    for r in results:
        ratio = r["K_CM"] / r["E_K"]
        pts.append({"N": r["N"], "restitution": r["restitution"], "Gamma": r.get("Gamma"),
                    "K_CM_over_E_K": ratio,
                    "K_CM_over_E_K_err": ratio * math.hypot(r["K_CM_err"] / r["K_CM"], r["E_K_err"] / r["E_K"]),
                    "zeta": r.get("zeta"), "zeta_err": r.get("zeta_err"),
                    "P_b_scaled": r.get("P_b_scaled"), "P_b_scaled_err": r.get("P_b_scaled_err")})
    return sorted(pts, key=lambda p: (p["N"], p["restitution"], p["Gamma"] or 0))


def spectrum_points(results):
    """Per point of a spectrum figure: the merged fits in both bands and the energy ratios."""
    pts = []
    for r in results:
        sc = r["scene"]
        p = {"N": sc["N"], "restitution": sc["restitution"], "Gamma": sc["boundary"].get("Gamma"),
             "lambda": r.get("lambda"), "replicas": r["replicas"], "samples": r["samples"],
             "T_c_over_g": r["sim_time_c_over_g"],
             "K_CM_over_kT_half": r.get("K_CM_over_kT_half"), "K_CM_over_kT_half_err": r.get("K_CM_over_kT_half_err"),
             "K_CM_over_E_K": r.get("K_CM_over_E_K"), "fits": []}
        for fit in r["fits"]:
            p["fits"].append({k: fit[k] for k in ("band", "mu_hat", "mu_hat_err", "omega_hat", "omega_hat_err",
                                                  "amplitude", "amplitude_err") if k in fit})
        pts.append(p)
    return sorted(pts, key=lambda p: (p["N"], -p["restitution"], p["Gamma"] or 0))


def profile_points(results):
    """Per Fig. 10 run: where the time-averaged packing fraction peaks (10 d bins), its value
    there and in the lowest bin, and whether the densest layer floats (density inversion)."""
    pts = []
    for r in results:
        p = r["profile"]
        k = max(1, int(round(10 / p["bin_hat"])))
        z, phi, e = rebin(*above_contact(p), k)
        m = max(range(len(phi)), key=phi.__getitem__)
        pts.append({"N": r["N"], "restitution": r["restitution"], "lambda": r["lambda"],
                    "peak_z_hat": z[m], "peak_packing_fraction": phi[m], "peak_err": e[m],
                    "wall_packing_fraction": phi[0], "wall_err": e[0],
                    "K_CM_over_kT_half": r["K_CM"] / (r["E_K"] / 2),
                    "K_CM_over_kT_half_err": r["K_CM"] / (r["E_K"] / 2) *
                    math.hypot(r["K_CM_err"] / r["K_CM"], r["E_K_err"] / r["E_K"]), "frames": p["frames"]})
    return sorted(pts, key=lambda p: p["lambda"])


def write_points(path, figure, size, points):
    if path:
        with open(path, "w") as out:
            json.dump({"figure": figure, "size": size, "points": points}, out, indent=1)

"""The paper's parameter sweeps as scene dictionaries (units m = g = 1; 1D: plate omega = 1)."""


def plate_scene(N, r, Gamma, duration, warmup):
    # g = omega = 1: A0 = Gamma; d drops out in 1D (docs/physics.md §1). The gas's time scale
    # c/g grows with A0 omega, i.e. with Gamma: runs above Gamma = 160 are lengthened in
    # proportion (a quick Gamma = 2560 run of fixed length was still heating up: K_CM/E_K 2.9
    # against 0.92 at steady state).
    stretch = max(1.0, Gamma / 160.0)
    # A nearly elastic gas settles as slowly as it loses energy, ~1 / (1 - r): the warm-up of
    # r = 0.999 is ten times r = 0.99's (at 0.99's, a quick Gamma = 640 run was still heating,
    # E_K +7 % and the COM's V_z^2 +53 % between its halves). At most ten times: the grid's cost.
    settle = min(10.0, max(1.0, 0.01 / (1.0 - r))) if r < 1.0 else 10.0
    duration, warmup = duration * stretch, warmup * stretch * settle
    return {"dimension": 1, "N": N, "restitution": r, "duration": duration, "warmup": warmup,
            "boundary": {"type": "vibrating_plate", "Gamma": Gamma, "omega": 1.0}}


def thermal_2d_scene(N, r, duration, warmup):
    return {"dimension": 2, "N": N, "L_hat": 10, "restitution": r, "duration": duration,
            "warmup": warmup, "boundary": {"type": "thermal_wall", "Lambda": 1000}}


def thermal_3d_scene(r, duration, warmup):
    # config/scenes/thermal_3d.yaml's bed: 1000 spheres on a 10 x 10 base, ten monolayers.
    return {"dimension": 3, "N": 1000, "L_hat": 10, "restitution": r, "duration": duration,
            "warmup": warmup, "boundary": {"type": "thermal_wall", "Lambda": 100}}


def vibrated_3d_scene(N, r, Gamma, duration, warmup):
    # config/scenes/vibrated_3d.yaml's plate (omega = 1, elastic plate) under N spheres.
    return {"dimension": 3, "N": N, "L_hat": 10, "restitution": r, "duration": duration, "warmup": warmup,
            "boundary": {"type": "vibrating_plate", "Gamma": Gamma, "omega": 1.0, "restitution": 1.0}}


def replicas_of(scene, replicas):
    """A spectrum point: `replicas` independent runs of the scene, made by one simulate process
    (--replicas: replica 0 is seed 1, replica k the seed simulate derives from it)."""
    return {"scene": dict(scene, seed=1), "replicas": replicas}


def spectra_1d(quick, long_runs, replicas):
    T = 2.0e6 if long_runs else 2.0e5  # omega = 1: T / 2 pi plate periods
    pts = [(100, 0.99, 160), (20, 0.99, 40), (100, 0.999, 640)] if quick else \
        [(10, 0.99, 40), (20, 0.99, 160), (100, 0.99, 160), (100, 0.999, 640), (100, 0.9999, 2560), (1000, 0.999, 160)]
    return [replicas_of(plate_scene(N, r, G, T, T / 10), replicas) for N, r, G in pts]


def spectra_2d(quick, long_runs, replicas, elastic):
    # Durations in units of d = g = 1, about 300 c/g per replica in quick runs (c/g is about 45
    # in the nearly elastic gas and 12-25 in the strongly inelastic one).
    stretch = 10.0 if long_runs else 1.0
    if elastic:
        pts = [(100, 0.9999, 1.3e4), (200, 0.999, 1.3e4)] if quick else \
            [(100, 0.9999, 1.3e4), (200, 0.9995, 1.3e4), (200, 0.999, 1.3e4), (500, 0.9999, 1.3e4)]
    else:
        pts = [(200, 0.99, 6.0e3), (500, 0.99, 3.5e3)] if quick else \
            [(200, 0.98, 4.0e3), (200, 0.99, 6.0e3), (500, 0.995, 5.0e3), (500, 0.99, 3.5e3)]
    return [replicas_of(thermal_2d_scene(N, r, T * stretch, T * stretch / 10), replicas) for N, r, T in pts]


def profiles_2d(quick, long_runs):
    # Fig. 10: N = 500 across lambda_c (lambda = 0.89, 1.77, 2.80).
    T = 1.0e4 if long_runs else 1.0e3
    return [thermal_2d_scene(500, r, T, T / 5) for r in (0.9998, 0.9992, 0.998)]


def grids(quick, long_runs=None, replicas=None):
    """The sweeps; long_runs (default: not quick) sets the run lengths independently of the
    grid, so that the quick grid's points can be run at the default length for references."""
    long_runs = (not quick) if long_runs is None else long_runs
    T1 = 2.0e6 if long_runs else 2.0e4       # 1D averaged time (omega = 1: T / 2 pi periods)
    T2 = 1.0e5 if long_runs else 2.0e3       # 2D
    Ns = [10, 100] if quick else [10, 20, 100, 1000]
    rs = [0.9, 0.99, 0.999] if quick else [0.8, 0.9, 0.95, 0.99, 0.999, 0.9999]
    gammas = [10, 40, 160, 640] if quick else [10, 20, 40, 80, 160, 320, 640]
    sweep1 = [plate_scene(N, r, G, T1, T1 / 10) for N in Ns for r in rs for G in gammas]
    fig5 = [plate_scene(100, r, G, T1, T1 / 10) for r in ([0.99, 0.999] if quick else [0.99, 0.999, 0.9999])
            for G in ([10, 160, 2560] if quick else [10, 40, 160, 640, 2560])]
    sweep2 = [thermal_2d_scene(N, r, T2, T2 / 10) for N in ([200, 500] if quick else [100, 200, 500, 1000])
              for r in ([0.999, 0.99] if quick else [0.9999, 0.9995, 0.999, 0.998, 0.995, 0.99])]
    R = replicas or (2 if quick else 4)
    fig7 = spectra_2d(quick, long_runs, R, elastic=False)
    # 3D: a warm-up of 2e3 settles the r = 0.999 bed (its c/g is ~10 time units).
    T3 = 1.0e4 if long_runs else 2.0e3
    rs3 = [0.999, 0.99, 0.98] if quick else [0.999, 0.995, 0.99, 0.985, 0.98]
    thermal3 = [replicas_of(thermal_3d_scene(r, T3, 2.0e3), R) for r in rs3]
    plate3 = [replicas_of(vibrated_3d_scene(N, r, 40, T3, 2.0e3), R)
              for N, r in ([(1000, 0.95), (500, 0.95)] if quick else [(1000, 0.95), (500, 0.95), (1000, 0.98)])]
    return {"1": sweep1, "2": sweep1, "5": fig5, "8": sweep2, "9": sweep2,
            "4": spectra_1d(quick, long_runs, R), "6": spectra_2d(quick, long_runs, R, elastic=True),
            "7": fig7, "11": fig7, "10": profiles_2d(quick, long_runs),
            "3d-4": plate3, "3d-9": thermal3, "3d-11": thermal3}


# The paper's eleven, then 3D analogues of Fig. 4 (the plate), Fig. 9 (K_CM / (kT/2) and mu-hat
# against the inelasticity on the thermal wall) and Fig. 11 (those spectra rescaled by K_CM).
FIGURES = ("1", "2", "3", "4", "5", "6", "7", "8", "9", "10", "11", "3d-4", "3d-9", "3d-11")


SPECTRUM_FIGURES = ("4", "6", "7", "11", "3d-4", "3d-9", "3d-11")

"""What the package's scripts share: finding the binaries, the paper's parameter grids, the run
store, the figures and the Slurm submission (scripts/reproduce is their command line)."""

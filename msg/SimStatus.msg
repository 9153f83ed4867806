# Decimated scalar status (10-100 Hz of wall time): every field plots with rqt_plot by path,
# e.g. /simulator/status/Z. No arrays, no strings.
Header header             # stamp: simulated time
float64 sim_time          # the clock [time]: goes on across segments, never back
uint32 segment            # segments streamed (a reset or new physics starts the next)
float64 segment_time      # this segment's own time since its warm-up [time]
bool warming_up           # a new segment is warming up: nothing streams meanwhile
float64 Z                 # COM height at sim_time [length]
float64 V_z               # [length/time]
float64 E_K               # kinetic energy per particle [energy]
float64 achieved_real_time_factor  # simulated time per wall second, measured (0 while nothing streams)
float64 events_per_second # events per wall second, measured
float64 energy_residual   # relative energy audit of the whole run (round-off when all is well)
bool collapsed            # inelastic collapse flagged: the run has stopped
bool paused
uint64 events
uint64 samples            # samples streamed so far
float64 wall_seconds      # since the stream started

# Where the analysis stands, at every analysis: how far the record is from a fit and how long
# that takes at the pace the record grows. Every field is a number from the first message on
# (rqt_plot autoscales over what it plots); ~fit itself is published only when there is a fit.
Header header              # stamp: the newest telemetry's (simulated time, never going back)
string state               # waiting_for_scene, collecting, fitted, not_steady (no fit: the record drifts), refused
string reason              # why there is no fit yet, with the forecast ("" when fitted)
bool fitted                # the first band has a fit: ~fit carries it
uint64 samples             # samples in the record (several replicas: each has this many)
uint32 replicas            # independent replicas merged
uint32 segments            # records started: a reset or new physics starts the record again
float64 sim_time_c_over_g  # the record's length [c/g] (0 before 64 samples)
float64 needed_c_over_g    # the length the first band's fit needs [c/g]: this record's forecast, or typical; 0 when fitted
bool forecast              # needed_c_over_g is this record's forecast (false: the typical length)
float64 pace_c_over_g_per_s   # how fast the record grows, measured [c/g per wall s]
float64 seconds_to_fit     # the forecast at that pace [wall s]; 0: fitted or no forecast
int8 steady                # 1 steady, 0 not (steady_note says why), -1 too short to tell
string steady_note
uint64 gaps                # sequence gaps seen in the telemetry
uint64 lost_samples
bool refused               # a collapsed stream: not analysed (reason says why)

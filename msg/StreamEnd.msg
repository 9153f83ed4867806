# How and why a stream ended (latched; in a bag, after its last telemetry). A consumer refuses to
# analyse a collapsed stream by default, and says when a stream was not a steady state.
Header header             # stamp: simulated time the engine reached
string stop_reason        # none (ran to its end), collapsed, max_events, max_wall_seconds,
                          # resolution_lost; or why it was cut off: interrupted, reset, new_scene
bool collapsed            # inelastic collapse: the last samples are a collapsing cluster
bool complete             # every planned sample was produced
uint64 samples            # samples produced: indices 0 .. samples - 1
string note               # the early-stop note ("" for a complete stream)
int8 steady               # 1 steady, 0 not (steady_note says why), -1 too few blocks to tell
string steady_note

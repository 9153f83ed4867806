# The scene of a stream (latched, and in every bag): what an analyzer needs to scale and fit.
Header header
string yaml               # the full scene; core::load_scene_yaml reads it back exactly
uint8 dimension
uint32 N
float64 restitution
float64 sample_interval   # of the telemetry [time]

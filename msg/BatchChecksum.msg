# CRC-32 (zlib's) of the serialized telemetry messages of one batch, written into a bag right
# after them and in the same chunk: analyze_bag names a damaged batch instead of analysing it.
Header header
uint64 first_sample      # the batch's, as in its telemetry messages
uint32 com               # of /telemetry/com
uint32 horizontal        # of /telemetry/horizontal (0 where the scene has none)
uint32 plate             # of /telemetry/plate (0 where the scene has none)

# CRC-32 (zlib's) of the telemetry messages of one batch (each one's first_sample, then its
# t_first and sample_interval for com, then its arrays' bytes in field order; not the headers),
# written into a bag right after them and in the same chunk: analyze_bag names a damaged batch
# instead of analysing it. One more, written right after /scene with first_sample 2^64 - 1 (no
# batch's), holds in `com` the scene's: CRC-32 of its yaml and sample_interval.
Header header
uint64 first_sample      # the batch's, as in its telemetry messages
uint32 com               # of /telemetry/com
uint32 horizontal        # of /telemetry/horizontal (0 where the scene has none)
uint32 plate             # of /telemetry/plate (0 where the scene has none)

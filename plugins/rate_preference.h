/* The frame rate a stream's consumer will show, told to the stream's source. smplrender drops or
 * repeats poses to give the rate asked of it; a motion file read at a higher rate would have every
 * pose retargeted and fitted, most of them never drawn. So an element that keeps its stream's rate
 * (smplrender, smplposegen; skelretarget as a GstBaseTransform does this itself) answers a caps
 * query on its sink with its template at each fixed rate its downstream asks for first, then the
 * template at any rate: motionparse resamples to the first rate it is offered, and a source that
 * cannot (a camera) keeps its own. */
#ifndef AT_RATE_PREFERENCE_H
#define AT_RATE_PREFERENCE_H

#include <gst/gst.h>

/* The caps answer for a sink pad whose stream leaves by `srcpad` at the same rate: `templ` at
 * each fixed, non-zero frame rate of `srcpad`'s peer's caps, then `templ` as it is; intersected
 * with `filter` (the query's, may be NULL) in the filter's order. Transfer full. */
GstCaps* at_caps_preferring_downstream_rate(GstPad* srcpad, GstCaps* templ, GstCaps* filter);

/* Answers a caps query on `sinkpad` that way (its template, the peer of `srcpad`). */
gboolean at_answer_caps_query_with_downstream_rate(GstPad* sinkpad, GstPad* srcpad, GstQuery* query);

/* Of `peer` (a downstream's caps for a stream made at `fps_n`/`fps_d`), the structures that take
 * that rate first: a preferred rate is for sources that can resample, not for an element that
 * makes one output per input. Transfer full; `peer` is not taken. */
GstCaps* at_caps_taking_rate_first(GstCaps* peer, gint fps_n, gint fps_d);

#endif

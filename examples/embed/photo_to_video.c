/* The product's main job in a C application: photos of a person and a motion file in, a video of
 * that person performing the motion out, with the elements built and set up through the GStreamer
 * API (what `actiontransfer transfer PHOTO... --motion FILE -o OUT` does with a pipeline line).
 *
 *   photo_to_video [--size WxH] [--fps N] PHOTO [PHOTO...] MOTION OUT.mp4|OUT.webm
 *
 * Three graphs, one after the other:
 *   1. the motion checked: filesrc ! motionparse ! fakesink (a bad file fails in a second, not
 *      after the target step);
 *   2. the target profile (written to OUT's name + .target, kept for reuse), one branch per photo:
 *        filesrc ! decodebin ! videoconvert ! concat ! poseestimate tracking=false mask=matte
 *        ! uvtexturefuse location=OUT.target ! fakesink
 *   3. the transfer:
 *        filesrc ! motionparse ! skelretarget target=DIR ! smplposegen target=DIR ! smplrender target=DIR
 *        ! video/x-raw,framerate=N/1[,width=W,height=H] ! queue ! videoconvert
 *        ! x264enc ! h264parse ! mp4mux ! filesink      (.webm: vp8enc ! webmmux)
 * Progress comes from position and duration queries twice a second; the first error on the bus
 * ends the run with one line naming the file at fault and status 1, and so does a graph that gives
 * nothing for ACTIONTRANSFER_STALL_SECONDS (default 60; the target's fit gets that per photo). */
#include <errno.h>
#include <gst/gst.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

enum { kMaxPhotos = 8 };

static const char* g_photos[kMaxPhotos];
static int g_photo_count;
static gint g_photos_in;        /* photos that reached uvtexturefuse (streaming thread) */
static gint g_bad_photo = -1;   /* the first photo uvtexturefuse skipped */
static gchar* g_bad_reason;
static gint g_frames_of_photo[kMaxPhotos];
static gint g_frames;           /* frames out of smplrender (streaming thread) */
static const char* g_part;      /* the unfinished video, removed when we give up */

/* One line naming the file, unless the element's message names it already. */
static int fail(const char* file, const char* message) {
  gchar* base = g_path_get_basename(file);
  if (strstr(message, base)) {
    fprintf(stderr, "photo_to_video: error: %s\n", message);
  } else {
    fprintf(stderr, "photo_to_video: error: %s: %s\n", file, message);
  }
  g_free(base);
  return 1;
}

static gint64 stall_limit(void) {
  /* Seconds, decimals allowed (0.5); anything else, or not above 0, is the default. */
  const char* s = g_getenv("ACTIONTRANSFER_STALL_SECONDS");
  const double seconds = s ? g_ascii_strtod(s, NULL) : 60.0;
  return (gint64)((seconds > 0 ? seconds : 60.0) * G_USEC_PER_SEC);
}

static GstElement* make(GstElement* bin, const char* factory, const char* name) {
  GstElement* e = gst_element_factory_make(factory, name);
  if (!e) {
    fprintf(stderr, "photo_to_video: error: the GStreamer element %s is not installed (GST_PLUGIN_PATH for ours)\n", factory);
    if (g_part) remove(g_part);
    exit(1);
  }
  gst_bin_add(GST_BIN(bin), e);
  return e;
}

static void link_or_die(GstElement* a, GstElement* b) {
  if (!gst_element_link(a, b)) {
    fprintf(stderr, "photo_to_video: error: cannot link %s to %s\n", GST_OBJECT_NAME(a), GST_OBJECT_NAME(b));
    if (g_part) remove(g_part);
    exit(1);
  }
}

/* decodebin makes its pad once it knows the photo's format. */
static void on_decoded_pad(GstElement* decode, GstPad* pad, gpointer convert) {
  (void)decode;
  GstPad* sink = gst_element_get_static_pad(GST_ELEMENT(convert), "sink");
  if (!gst_pad_is_linked(sink)) gst_pad_link(pad, sink);
  gst_object_unref(sink);
}

/* A photo is one frame: what a file gives after its first (a video given as a photo, frames
 * stuck together) ends its branch, as the end of the file would. */
static GstPadProbeReturn first_frame_only(GstPad* pad, GstPadProbeInfo* info, gpointer seen) {
  (void)pad;
  if (g_atomic_int_add((gint*)seen, 1) == 0) return GST_PAD_PROBE_OK;
  gst_buffer_unref(GST_PAD_PROBE_INFO_BUFFER(info));
  GST_PAD_PROBE_INFO_FLOW_RETURN(info) = GST_FLOW_EOS;
  return GST_PAD_PROBE_HANDLED;
}

static GstPadProbeReturn count_photo(GstPad* pad, GstPadProbeInfo* info, gpointer data) {
  (void)pad, (void)info, (void)data;
  g_atomic_int_inc(&g_photos_in);
  return GST_PAD_PROBE_OK;
}

static GstPadProbeReturn count_frame(GstPad* pad, GstPadProbeInfo* info, gpointer data) {
  (void)pad, (void)info, (void)data;
  g_atomic_int_inc(&g_frames);
  return GST_PAD_PROBE_OK;
}

/* uvtexturefuse warns "frame N: ...; skipped" from its streaming thread while it handles that
 * photo, so this handler, called in that thread, knows which photo it was. */
static GstBusSyncReply note_skipped_photo(GstBus* bus, GstMessage* m, gpointer fuse) {
  (void)bus;
  if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_WARNING && GST_MESSAGE_SRC(m) == GST_OBJECT(fuse) && g_bad_photo < 0) {
    GError* error = NULL;
    gst_message_parse_warning(m, &error, NULL);
    if (g_str_has_prefix(error->message, "frame ")) {
      const char* reason = strchr(error->message, ':');
      g_bad_reason = g_strdup(reason ? reason + 2 : error->message);
      if (g_str_has_suffix(g_bad_reason, "; skipped")) g_bad_reason[strlen(g_bad_reason) - 9] = '\0';
      g_atomic_int_set(&g_bad_photo, g_atomic_int_get(&g_photos_in) - 1);
      g_clear_error(&error);
      gst_message_unref(m);
      return GST_BUS_DROP;  /* said once, as the error naming the photo */
    }
    g_clear_error(&error);
  }
  return GST_BUS_PASS;
}

/* The file a message's element works on: `files` pairs elements with file names. */
static const char* file_of(GstMessage* m, GstElement** elements, const char** files, int n, const char* otherwise) {
  for (int i = 0; i < n; ++i)
    if (GST_MESSAGE_SRC(m) == GST_OBJECT(elements[i]) || gst_object_has_as_ancestor(GST_MESSAGE_SRC(m), GST_OBJECT(elements[i])))
      return files[i];
  return otherwise;
}

typedef void (*ProgressFn)(GstElement* pipeline, gboolean done);

/* Runs a graph to its end: status 0 at EOS; 1 after an error (printed, naming the file of the
 * element at fault) or a stall. `progress` is called about twice a second; `counter` is what
 * moves while the graph works (no change for the stall limit: given up). */
static int run(GstElement* pipeline, GstElement** elements, const char** files, int n, const char* what, gint* counter,
               gint64 limit, ProgressFn progress) {
  GstBus* bus = gst_element_get_bus(pipeline);
  /* A graph that cannot start has usually said why on the bus already. */
  gboolean started = gst_element_set_state(pipeline, GST_STATE_PLAYING) != GST_STATE_CHANGE_FAILURE;
  gint64 last_change = g_get_monotonic_time(), next_report = last_change;
  gint seen = counter ? g_atomic_int_get(counter) : 0;
  int status = -1;
  while (status < 0) {
    GstMessage* m = gst_bus_timed_pop_filtered(bus, (started ? 100 : 1000) * GST_MSECOND,
                                               GST_MESSAGE_ERROR | GST_MESSAGE_EOS | GST_MESSAGE_WARNING);
    GError* error = NULL;
    if (m && GST_MESSAGE_TYPE(m) == GST_MESSAGE_ERROR) {
      gst_message_parse_error(m, &error, NULL);
      /* After a skipped photo, "no usable photo" is its consequence: the caller names the photo. */
      status = g_atomic_int_get(&g_bad_photo) >= 0 ? 1 : fail(file_of(m, elements, files, n, what), error->message);
    } else if (m && GST_MESSAGE_TYPE(m) == GST_MESSAGE_WARNING) {
      gst_message_parse_warning(m, &error, NULL);
      fprintf(stderr, "photo_to_video: warning: %s: %s\n", file_of(m, elements, files, n, what), error->message);
    } else if (m && GST_MESSAGE_TYPE(m) == GST_MESSAGE_EOS) {
      status = 0;
    } else if (!m && !started) {
      status = fail(what, "the graph does not start");
    }
    g_clear_error(&error);
    if (m) gst_message_unref(m);
    if (status >= 0) break;
    if (g_atomic_int_get(&g_bad_photo) >= 0) status = 1;  /* said by the caller, naming the photo */
    const gint64 now = g_get_monotonic_time();
    if (counter && g_atomic_int_get(counter) != seen) seen = g_atomic_int_get(counter), last_change = now;
    if (status < 0 && now - last_change > limit) {
      char text[96];
      snprintf(text, sizeof text, "nothing came out for %g s: given up", (double)limit / G_USEC_PER_SEC);
      status = fail(what, text);
    }
    if (status < 0 && progress && now >= next_report) {
      progress(pipeline, FALSE);
      next_report = now + G_USEC_PER_SEC / 2;
    }
  }
  if (status == 0 && progress) progress(pipeline, TRUE);
  if (status && progress && isatty(STDOUT_FILENO)) printf("\n");  /* end the rewritten line */
  gst_object_unref(bus);
  gst_element_set_state(pipeline, GST_STATE_NULL);
  return status;
}

/* "progress: 42% (1.2 of 2.9 s, 36 frames)", rewritten in place on a terminal, a line otherwise. */
static GstElement* g_render;
static void transfer_progress(GstElement* pipeline, gboolean done) {
  gint64 position = -1, duration = -1;
  gst_element_query_position(g_render, GST_FORMAT_TIME, &position);
  gst_element_query_duration(pipeline, GST_FORMAT_TIME, &duration);
  if (done && duration > 0) position = duration;  /* EOS: every frame of the motion is out */
  const gboolean tty = isatty(STDOUT_FILENO);
  if (duration > 0 && position >= 0) {
    const double fraction = position > duration ? 1.0 : (double)position / duration;
    printf("%sprogress: %3.0f%% (%.1f of %.1f s, %d frames)%s", tty ? "\r" : "", 100 * fraction, position / 1e9,
           duration / 1e9, g_atomic_int_get(&g_frames), tty && !done ? "" : "\n");
  } else {
    printf("%sprogress: %d frames%s", tty ? "\r" : "", g_atomic_int_get(&g_frames), tty && !done ? "" : "\n");
  }
  fflush(stdout);
}

/* 1. The motion, parsed once to nowhere. */
static int check_motion(const char* motion) {
  GstElement* check = gst_pipeline_new("check");
  GstElement* check_src = make(check, "filesrc", NULL);
  GstElement* check_parse = make(check, "motionparse", NULL);
  GstElement* check_sink = make(check, "fakesink", NULL);
  g_object_set(check_src, "location", motion, NULL);
  link_or_die(check_src, check_parse);
  link_or_die(check_parse, check_sink);
  GstElement* check_parts[] = {check};
  const char* check_files[] = {motion};
  const int status = run(check, check_parts, check_files, 1, motion, NULL, stall_limit(), NULL);
  gst_object_unref(check);
  return status;
}

/* 2. The target profile from the photos, in order (the first is the main view: its camera and
 * background are the video's). */
static int make_target(const char* target) {
  printf("target: %d photo%s -> %s\n", g_photo_count, g_photo_count > 1 ? "s" : "", target);
  fflush(stdout);
  GstElement* fusing = gst_pipeline_new("target");
  GstElement* concat = make(fusing, "concat", NULL);
  GstElement* estimate = make(fusing, "poseestimate", NULL);
  GstElement* fuse = make(fusing, "uvtexturefuse", NULL);
  GstElement* atlas_sink = make(fusing, "fakesink", NULL);
  GstElement* photo_parts[kMaxPhotos * 3];
  const char* photo_files[kMaxPhotos * 3];
  for (int i = 0; i < g_photo_count; ++i) {
    GstElement* src = make(fusing, "filesrc", NULL);
    GstElement* decode = make(fusing, "decodebin", NULL);
    GstElement* convert = make(fusing, "videoconvert", NULL);
    g_object_set(src, "location", g_photos[i], NULL);
    link_or_die(src, decode);
    g_signal_connect(decode, "pad-added", G_CALLBACK(on_decoded_pad), convert);
    link_or_die(convert, concat);  /* a new concat pad each time: played in this order */
    GstPad* decoded = gst_element_get_static_pad(convert, "src");
    gst_pad_add_probe(decoded, GST_PAD_PROBE_TYPE_BUFFER, first_frame_only, &g_frames_of_photo[i], NULL);
    gst_object_unref(decoded);
    photo_parts[3 * i] = src, photo_parts[3 * i + 1] = decode, photo_parts[3 * i + 2] = convert;
    photo_files[3 * i] = photo_files[3 * i + 1] = photo_files[3 * i + 2] = g_photos[i];
  }
  /* Photos are unrelated frames: each is detected on its own, and the person's mask keeps the
   * background out of the texture. */
  g_object_set(estimate, "tracking", FALSE, "mask", 2, NULL);  /* 2: the matte (1: BlazePose's mask) */
  g_object_set(fuse, "location", target, "atlas-size", 512, NULL);
  g_object_set(atlas_sink, "sync", FALSE, NULL);
  link_or_die(concat, estimate);
  link_or_die(estimate, fuse);
  link_or_die(fuse, atlas_sink);
  GstPad* fuse_sink = gst_element_get_static_pad(fuse, "sink");
  gst_pad_add_probe(fuse_sink, GST_PAD_PROBE_TYPE_BUFFER, count_photo, NULL, NULL);
  gst_object_unref(fuse_sink);
  GstBus* bus = gst_element_get_bus(fusing);
  gst_bus_set_sync_handler(bus, note_skipped_photo, fuse, NULL);
  gst_object_unref(bus);
  const gint64 started = g_get_monotonic_time();
  /* The fit runs after the last photo with nothing to count: a longer limit, by the photos. */
  const int status = run(fusing, photo_parts, photo_files, 3 * g_photo_count, target, &g_photos_in,
                         stall_limit() * (1 + g_photo_count), NULL);
  gst_object_unref(fusing);
  if (g_bad_photo >= 0 && g_bad_photo < g_photo_count) {
    gchar* text = g_str_has_prefix(g_bad_reason, "no person") ? g_strdup("nobody found in the photo")
                                                               : g_strdup_printf("not usable as a photo of the target: %s", g_bad_reason);
    fail(g_photos[g_bad_photo], text);
    g_free(text);
    return 1;
  }
  if (!status) printf("target: done in %.1f s\n", (g_get_monotonic_time() - started) / 1e6);
  return status;
}

/* 3. The transfer into the video. */
static int transfer(const char* motion, const char* target, const char* out, const char* part, gboolean mp4, int width,
                    int height, int fps) {
  GstElement* pipeline = gst_pipeline_new("transfer");
  GstElement* src = make(pipeline, "filesrc", NULL);
  GstElement* parse = make(pipeline, "motionparse", NULL);
  GstElement* retarget = make(pipeline, "skelretarget", NULL);
  GstElement* posegen = make(pipeline, "smplposegen", NULL);
  GstElement* render = make(pipeline, "smplrender", NULL);
  GstElement* size = make(pipeline, "capsfilter", NULL);
  GstElement* queue = make(pipeline, "queue", NULL);
  GstElement* convert = make(pipeline, "videoconvert", NULL);
  GstElement* sink = make(pipeline, "filesink", NULL);
  g_object_set(src, "location", motion, NULL);
  /* The same profile on the three: the target's bones, body shape, texture, camera and background;
   * trajectory=fit starts the motion where the target stood, facing as it did. */
  g_object_set(retarget, "target", target, NULL);
  gst_util_set_object_arg(G_OBJECT(retarget), "trajectory", "fit");
  g_object_set(posegen, "target", target, NULL);
  g_object_set(render, "target", target, NULL);
  GstCaps* caps = gst_caps_new_simple("video/x-raw", "framerate", GST_TYPE_FRACTION, fps, 1, NULL);
  if (width) gst_caps_set_simple(caps, "width", G_TYPE_INT, width, "height", G_TYPE_INT, height, NULL);
  g_object_set(size, "caps", caps, NULL);
  gst_caps_unref(caps);
  g_object_set(queue, "max-size-buffers", 4, NULL);  /* the renderer runs ahead of the encoder by a few frames only */
  g_object_set(sink, "location", part, NULL);
  GstElement* encode_first = NULL;
  GstElement* mux = NULL;
  if (mp4) {
    GstElement* i420 = make(pipeline, "capsfilter", NULL);
    GstElement* encode = make(pipeline, "x264enc", NULL);
    GstElement* h264 = make(pipeline, "h264parse", NULL);
    mux = make(pipeline, "mp4mux", NULL);
    GstCaps* planar = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING, "I420", NULL);
    g_object_set(i420, "caps", planar, NULL);
    gst_caps_unref(planar);
    gst_util_set_object_arg(G_OBJECT(encode), "speed-preset", "veryfast");
    link_or_die(i420, encode);
    link_or_die(encode, h264);
    link_or_die(h264, mux);
    encode_first = i420;
  } else {
    GstElement* encode = make(pipeline, "vp8enc", NULL);
    mux = make(pipeline, "webmmux", NULL);
    g_object_set(encode, "deadline", (gint64)1, "cpu-used", 8, NULL);
    link_or_die(encode, mux);
    encode_first = encode;
  }
  link_or_die(src, parse);
  link_or_die(parse, retarget);
  link_or_die(retarget, posegen);
  link_or_die(posegen, render);
  link_or_die(render, size);
  link_or_die(size, queue);
  link_or_die(queue, convert);
  link_or_die(convert, encode_first);
  link_or_die(mux, sink);
  GstPad* rendered = gst_element_get_static_pad(render, "src");
  gst_pad_add_probe(rendered, GST_PAD_PROBE_TYPE_BUFFER, count_frame, NULL, NULL);
  gst_object_unref(rendered);
  g_render = render;
  /* Errors up to the renderer are the motion's (or the profile's, named in the message); after
   * it, the output's. */
  GstElement* parts[] = {src, parse, retarget, posegen, render};
  const char* files[] = {motion, motion, motion, motion, motion};
  int status = run(pipeline, parts, files, 5, out, &g_frames, stall_limit(), transfer_progress);
  gst_object_unref(pipeline);
  if (status == 0 && g_frames == 0) status = fail(motion, "no frames came out");
  return status;
}

int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  int width = 0, height = 0, fps = 30, first = 1;
  for (; first + 1 < argc && argv[first][0] == '-'; first += 2) {
    if (!strcmp(argv[first], "--size") && sscanf(argv[first + 1], "%dx%d", &width, &height) == 2 && width >= 16 && height >= 16)
      continue;
    if (!strcmp(argv[first], "--fps") && (fps = atoi(argv[first + 1])) >= 1 && fps <= 240) continue;
    first = argc;  /* an unknown or bad option: the usage below */
  }
  const int inputs = argc - first;
  const char* out = inputs >= 3 ? argv[argc - 1] : "";
  const gboolean mp4 = g_str_has_suffix(out, ".mp4"), webm = g_str_has_suffix(out, ".webm");
  if (inputs < 3 || inputs - 2 > kMaxPhotos || (!mp4 && !webm)) {
    fprintf(stderr, "usage: photo_to_video [--size WxH] [--fps N] PHOTO [PHOTO...] MOTION OUT.mp4|OUT.webm   (1 to %d photos)\n",
            kMaxPhotos);
    return 2;
  }
  const char* motion = argv[argc - 2];
  g_photo_count = inputs - 2;
  for (int i = 0; i < g_photo_count; ++i) g_photos[i] = argv[first + i];
  for (int i = 0; i <= g_photo_count; ++i) {
    const char* input = i < g_photo_count ? g_photos[i] : motion;
    if (!g_file_test(input, G_FILE_TEST_IS_REGULAR)) return fail(input, "no such file");
  }
  if ((mp4 && (width % 2 || height % 2))) return fail(out, "H.264 takes even sizes only (--size)");
  /* The profile beside the output (walk.mp4 -> walk.target); the video written under a hidden
   * name and renamed when complete, so a failed run never leaves a file that looks finished. */
  gchar* target = g_strdup_printf("%.*s.target", (int)(strrchr(out, '.') - out), out);
  gchar* dir = g_path_get_dirname(out);
  gchar* base = g_path_get_basename(out);
  gchar* part = g_strdup_printf("%s/.%s.part", dir, base);
  /* An output that cannot be written is refused before the work, not after it. */
  if (!g_file_test(dir, G_FILE_TEST_IS_DIR)) return fail(out, "no such folder");
  FILE* probe = fopen(part, "wb");
  if (!probe) return fail(out, g_strerror(errno));
  fclose(probe);
  g_part = part;

  int status = check_motion(motion) || make_target(target) || transfer(motion, target, out, part, mp4, width, height, fps);
  if (status) {
    remove(part);
  } else if (rename(part, out) != 0) {
    status = fail(out, "cannot rename the finished video into place");
  } else {
    printf("%s: %d frames\n", out, g_frames);
  }
  g_free(target), g_free(dir), g_free(base), g_free(part);
  return status;
}

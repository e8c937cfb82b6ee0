#!/usr/bin/python3
"""Photos of a person and a motion file in, a video of that person performing the motion out,
through PyGObject: the elements made with Gst.ElementFactory.make and set up with set_property,
as a gst-launch-1.0 line would set them (what `actiontransfer transfer PHOTO... --motion FILE -o
OUT` does).

    transfer.py [--size WxH] [--fps N] PHOTO [PHOTO...] MOTION OUT.mp4|OUT.webm

The graphs, one after the other:
  1. the motion checked:  filesrc ! motionparse ! fakesink (a bad file fails at once, not after
     the target step);
  2. the target profile, OUT's name + .target (kept for reuse), one branch per photo:
       filesrc ! decodebin ! videoconvert ! concat ! poseestimate tracking=false mask=matte
       ! uvtexturefuse location=OUT.target ! fakesink
  3. the transfer:
       filesrc ! motionparse ! skelretarget target=DIR ! smplposegen target=DIR ! smplrender target=DIR
       ! video/x-raw,framerate=N/1[,width=W,height=H] ! queue ! videoconvert
       ! x264enc ! h264parse ! mp4mux ! filesink      (.webm: vp8enc ! webmmux)

Progress: a bar rewritten in place on a terminal, a line every tenth in a pipe or a log. Bad
input (a missing file, a motion file that does not parse, a photo with nobody in it, an output
that cannot be written) ends it with one line and status 1; so does a graph that gives nothing
for ACTIONTRANSFER_STALL_SECONDS (default 60).

Needs Debian's python3-gi and gir1.2-gstreamer-1.0 (scripts/setup installs them), and the
actiontransfer plugin on GST_PLUGIN_PATH (build/plugins) or installed.
"""
import argparse
import os
import sys
import time

PROG = os.path.basename(sys.argv[0])


class Failure(Exception):
    """What went wrong, and the file it is about: printed as one line."""

    def __init__(self, path, message):
        super().__init__(message)
        self.path = path
        self.message = message

    def __str__(self):
        # The element's message may name the file already (motionparse gives "FILE:LINE: ...").
        if self.path and os.path.basename(self.path) not in self.message:
            return f"{self.path}: {self.message}"
        return self.message


try:
    import gi

    gi.require_version("Gst", "1.0")
    from gi.repository import Gst
except (ImportError, ValueError) as e:
    # The pyenv python3 on PATH cannot see Debian's gi: say what to run instead.
    sys.exit(f"{PROG}: error: GStreamer's Python bindings are missing ({e}): run it with /usr/bin/python3, "
             "with python3-gi and gir1.2-gstreamer-1.0 installed (scripts/setup)")


def stall_limit():
    try:
        seconds = float(os.environ.get("ACTIONTRANSFER_STALL_SECONDS", "60"))  # decimals allowed
    except ValueError:
        seconds = 60
    return seconds if seconds > 0 else 60


def make(bin_, factory, **properties):
    """An element in the bin, with its properties set by their gst-launch names."""
    element = Gst.ElementFactory.make(factory, None)
    if element is None:
        raise Failure(None, f"the GStreamer element {factory} is not installed (GST_PLUGIN_PATH for actiontransfer's)")
    for name, value in properties.items():
        element.set_property(name.replace("_", "-"), value)
    bin_.add(element)
    return element


def link(*elements):
    for a, b in zip(elements, elements[1:]):
        if not a.link(b):
            raise Failure(None, f"cannot link {a.get_name()} to {b.get_name()}")


class Progress:
    """A bar on a terminal; lines at every tenth otherwise."""

    def __init__(self, stream=sys.stdout):
        self.stream = stream
        self.tty = stream.isatty()
        self.tenth = -1

    def update(self, fraction, position, duration, frames, done=False):
        if fraction is None:
            text = f"{frames} frames"
        else:
            text = f"{100 * fraction:3.0f}%  {position:.1f} of {duration:.1f} s  {frames} frames"
        if self.tty:
            width = 30
            filled = int(width * (fraction or 0))
            self.stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {text}" + ("\n" if done else ""))
        elif done or fraction is not None and int(10 * fraction) > self.tenth:
            self.tenth = int(10 * fraction) if fraction is not None else self.tenth
            self.stream.write(f"progress: {text}\n")
        self.stream.flush()

    def abandon(self):
        if self.tty:
            self.stream.write("\n")


def run(pipeline, file_of, default, counter=None, limit=None, progress=None, stop=None):
    """Plays a graph to its end. Errors raise Failure naming the file of the element at fault
    (`file_of(element)`, else `default`); nothing new from `counter()` for `limit` seconds is a
    stall; `progress()` is called twice a second and `progress(done=True)` at the end; `stop()` ends the run early when it says so."""
    limit = limit or stall_limit()
    bus = pipeline.get_bus()
    try:
        started = pipeline.set_state(Gst.State.PLAYING) != Gst.StateChangeReturn.FAILURE
        last_change = next_report = time.monotonic()
        seen = counter() if counter else 0
        while True:
            m = bus.timed_pop_filtered((100 if started else 1000) * Gst.MSECOND,
                                       Gst.MessageType.ERROR | Gst.MessageType.EOS | Gst.MessageType.WARNING)
            if m is not None and m.type == Gst.MessageType.ERROR:
                error, _ = m.parse_error()
                raise Failure(file_of(m.src) or default, error.message)
            if m is not None and m.type == Gst.MessageType.WARNING:
                warning, _ = m.parse_warning()
                print(f"{PROG}: warning: {Failure(file_of(m.src) or default, warning.message)}", file=sys.stderr)
            if m is not None and m.type == Gst.MessageType.EOS:
                if progress:
                    progress(done=True)  # while the graph still answers queries
                return
            if m is None and not started:
                raise Failure(default, "the graph does not start")
            if stop:
                stop()
            now = time.monotonic()
            if counter and counter() != seen:
                seen, last_change = counter(), now
            if now - last_change > limit:
                raise Failure(default, f"nothing came out for {limit:g} s: given up")
            if progress and now >= next_report:
                progress()
                next_report = now + 0.5
    finally:
        pipeline.set_state(Gst.State.NULL)


def check_motion(motion):
    pipeline = Gst.Pipeline.new("check")
    link(make(pipeline, "filesrc", location=motion), make(pipeline, "motionparse"), make(pipeline, "fakesink"))
    run(pipeline, lambda element: motion, motion)


def make_target(photos, target):
    print(f"target: {len(photos)} photo{'s' if len(photos) > 1 else ''} -> {target}", flush=True)
    pipeline = Gst.Pipeline.new("target")
    concat = make(pipeline, "concat")
    # Photos are unrelated frames: each is detected on its own, and the person's mask keeps the
    # background out of the texture.
    estimate = make(pipeline, "poseestimate", tracking=False, mask=True)
    fuse = make(pipeline, "uvtexturefuse", location=target, atlas_size=512)
    link(concat, estimate, fuse, make(pipeline, "fakesink", sync=False))
    owners = {}  # element -> the photo it reads
    for photo in photos:
        src = make(pipeline, "filesrc", location=photo)
        decode = make(pipeline, "decodebin")
        convert = make(pipeline, "videoconvert")
        link(src, decode)
        decode.connect("pad-added", lambda _, pad, convert=convert: pad.link(convert.get_static_pad("sink")))
        link(convert, concat)  # a new concat pad each time: the photos play in this order
        convert.get_static_pad("src").add_probe(Gst.PadProbeType.BUFFER, first_frame_only, [0])
        owners.update({src: photo, decode: photo, convert: photo})

    # uvtexturefuse warns "frame N: ...; skipped" from its streaming thread while it handles photo
    # N: the sync handler runs in that thread, so the count of photos in says which one.
    photos_in = [0]
    skipped = []

    def count(pad, info):
        photos_in[0] += 1
        return Gst.PadProbeReturn.OK

    def note_skipped(bus, m):
        if m.type == Gst.MessageType.WARNING and m.src == fuse and not skipped:
            warning, _ = m.parse_warning()
            if warning.message.startswith("frame "):
                skipped.append((photos_in[0] - 1, warning.message.split(": ", 1)[-1].removesuffix("; skipped")))
                return Gst.BusSyncReply.DROP  # said once, as the error naming the photo
        return Gst.BusSyncReply.PASS

    def stop():
        if skipped:
            index, reason = skipped[0]
            raise Failure(photos[index], "nobody found in the photo" if reason.startswith("no person")
                          else f"not usable as a photo of the target: {reason}")

    fuse.get_static_pad("sink").add_probe(Gst.PadProbeType.BUFFER, count)
    pipeline.get_bus().set_sync_handler(note_skipped)
    started = time.monotonic()

    def owner(element):
        while element is not None and element not in owners:
            element = element.get_parent()
        return owners.get(element)

    # The fit runs after the last photo with nothing to count: a longer limit, by the photos.
    try:
        run(pipeline, owner, target, counter=lambda: photos_in[0], limit=stall_limit() * (1 + len(photos)), stop=stop)
    except Failure:
        stop()  # a skipped photo is the cause of "no usable photo" at the end: name it
        raise
    finally:
        pipeline.get_bus().set_sync_handler(None)
    stop()
    print(f"target: done in {time.monotonic() - started:.1f} s", flush=True)


def first_frame_only(pad, info, seen):
    """A photo is one frame: what a file gives after its first (a video given as a photo, frames
    stuck together) ends its branch, as the end of the file would."""
    seen[0] += 1
    if seen[0] == 1:
        return Gst.PadProbeReturn.OK
    if seen[0] == 2:
        pad.push_event(Gst.Event.new_eos())  # later pushes on the pad get EOS: upstream stops
    return Gst.PadProbeReturn.DROP


def transfer(motion, target, part, webm, width, height, fps):
    pipeline = Gst.Pipeline.new("transfer")
    src = make(pipeline, "filesrc", location=motion)
    parse = make(pipeline, "motionparse")
    # The same profile on the three: the target's bones, body shape, texture, camera and
    # background; trajectory=fit starts the motion where the target stood, facing as it did.
    retarget = make(pipeline, "skelretarget", target=target)
    Gst.util_set_object_arg(retarget, "trajectory", "fit")
    posegen = make(pipeline, "smplposegen", target=target)
    render = make(pipeline, "smplrender", target=target)
    caps = f"video/x-raw,framerate={fps}/1" + (f",width={width},height={height}" if width else "")
    size = make(pipeline, "capsfilter", caps=Gst.Caps.from_string(caps))
    # The renderer runs ahead of the encoder by a few frames only.
    queue = make(pipeline, "queue", max_size_buffers=4)
    convert = make(pipeline, "videoconvert")
    if webm:
        encode = [make(pipeline, "vp8enc", deadline=1, cpu_used=8), make(pipeline, "webmmux")]
    else:
        encoder = make(pipeline, "x264enc")
        Gst.util_set_object_arg(encoder, "speed-preset", "veryfast")
        encode = [make(pipeline, "capsfilter", caps=Gst.Caps.from_string("video/x-raw,format=I420")), encoder,
                  make(pipeline, "h264parse"), make(pipeline, "mp4mux")]
    sink = make(pipeline, "filesink", location=part)
    link(src, parse, retarget, posegen, render, size, queue, convert, *encode, sink)

    frames = [0]

    def count(pad, info):
        frames[0] += 1
        return Gst.PadProbeReturn.OK

    render.get_static_pad("src").add_probe(Gst.PadProbeType.BUFFER, count)
    bar = Progress()

    def report(done=False):
        ok_p, position = render.query_position(Gst.Format.TIME)
        ok_d, duration = pipeline.query_duration(Gst.Format.TIME)
        if ok_d and duration > 0 and (done or ok_p and position >= 0):
            position = duration if done else min(position, duration)  # EOS: every frame of the motion is out
            bar.update(position / duration, position / Gst.SECOND, duration / Gst.SECOND, frames[0], done)
        else:
            bar.update(None, 0, 0, frames[0], done)

    # Errors up to the renderer are the motion's (or the profile's, named in the message); after
    # it, the output's.
    upstream = {src, parse, retarget, posegen, render}
    try:
        run(pipeline, lambda element: motion if element in upstream else None, part, counter=lambda: frames[0],
            progress=report)
    except Failure:
        bar.abandon()
        raise
    if frames[0] == 0:
        raise Failure(motion, "no frames came out")
    return frames[0]


def size_arg(text):
    try:
        w, h = (int(v) for v in text.split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError("WxH, e.g. 360x640")
    if not (16 <= w <= 7680 and 16 <= h <= 7680):
        raise argparse.ArgumentTypeError("16..7680 pixels each way")
    return w, h


def main():
    parser = argparse.ArgumentParser(prog=PROG, description="Photos of a person + a motion file -> a video of that "
                                     "person performing the motion (actiontransfer's elements through PyGObject).")
    parser.add_argument("--size", type=size_arg, help="output WxH (default: the first photo's)")
    parser.add_argument("--fps", type=int, default=30, choices=range(1, 241), metavar="N", help="frame rate (default 30)")
    parser.add_argument("photos", nargs="+", metavar="PHOTO", help="1 to 8 photos of the target person")
    parser.add_argument("motion", metavar="MOTION", help="BVH, TRC or actiontransfer JSON motion file")
    parser.add_argument("output", metavar="OUT", help=".mp4 (H.264) or .webm (VP8)")
    a = parser.parse_args()
    if len(a.photos) > 8:
        parser.error("at most 8 photos")
    stem, ext = os.path.splitext(a.output)
    if ext not in (".mp4", ".webm"):
        parser.error(f"{a.output}: name the output .mp4 or .webm")
    width, height = a.size or (0, 0)
    if ext == ".mp4" and (width % 2 or height % 2):
        raise Failure(a.output, "H.264 takes even sizes only (--size)")
    Gst.init(None)
    for path in a.photos + [a.motion]:
        if not os.path.isfile(path):
            raise Failure(path, "no such file")
    # The profile beside the output (walk.mp4 -> walk.target); the video written under a hidden
    # name and renamed when complete, so a failed run never leaves a file that looks finished.
    target = stem + ".target"
    folder = os.path.dirname(a.output) or "."
    part = os.path.join(folder, "." + os.path.basename(a.output) + ".part")
    if not os.path.isdir(folder):
        raise Failure(a.output, "no such folder")
    try:
        open(part, "wb").close()  # an output that cannot be written is refused before the work
    except OSError as e:
        raise Failure(a.output, e.strerror)
    try:
        check_motion(a.motion)
        make_target(a.photos, target)
        frames = transfer(a.motion, target, part, ext == ".webm", width, height, a.fps)
        os.replace(part, a.output)
    except BaseException:
        if os.path.exists(part):
            os.remove(part)
        raise
    print(f"{a.output}: {frames} frames")


if __name__ == "__main__":
    try:
        main()
    except Failure as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt:
        sys.exit(130)

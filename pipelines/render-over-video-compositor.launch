# The rendered body has a transparent background, so compositor lays it over any video: here a
# test pattern, the CMU walk 02_01 at 320x240 (343 poses at 120/s, 86 frames at 30/s).
# expect: walk_over_testsrc.webm 86
videotestsrc pattern=smpte num-buffers=86 ! video/x-raw,width=320,height=240,framerate=30/1 ! comp.sink_0
filesrc location=${DATA}/mocap/cmu/02_01.bvh ! motionparse ! skelretarget target-model=default ! smplposegen
  ! smplrender ! video/x-raw,width=320,height=240,framerate=30/1 ! comp.sink_1
compositor name=comp ! videoconvert ! vp8enc deadline=1 ! webmmux ! filesink location=${OUT}/walk_over_testsrc.webm

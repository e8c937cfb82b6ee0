# The same as VP8 in WebM, 1280x720 at 30 frames/s over a grey background, coloured by body part:
# the CMU walk 02_01 (343 poses at 120/s, so 86 frames).
# expect: walk_parts_vp8.webm 86
filesrc location=${DATA}/mocap/cmu/02_01.bvh ! motionparse ! skelretarget target-model=default ! smplposegen
  ! smplrender mode=parts background=#808080 ! video/x-raw,width=1280,height=720,framerate=30/1
  ! queue max-size-buffers=4 ! videoconvert ! vp8enc deadline=1 cpu-used=8 ! webmmux
  ! filesink location=${OUT}/walk_parts_vp8.webm

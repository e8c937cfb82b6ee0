# Motion capture to a video of the body model: retarget the CMU walk onto the model's skeleton,
# fit its pose, render it textured (the default checker atlas) at 640x480, 30 frames/s, H.264 in MP4.
# The queue lets rendering and encoding run on two cores.
# expect: walk_h264.mp4 249
filesrc location=${DATA}/mocap/cmu/131_01.bvh ! motionparse ! skelretarget target-model=default ! smplposegen
  ! smplrender ! video/x-raw,framerate=30/1 ! queue max-size-buffers=4 ! videoconvert ! video/x-raw,format=I420
  ! x264enc speed-preset=veryfast ! mp4mux ! filesink location=${OUT}/walk_h264.mp4

# Video to video: the person in the Sports2D clip found with BlazePose (world landmarks),
# retargeted onto the body model's skeleton, its pose fitted, the body rendered, H.264 in MP4.
# expect: sports2d_body.mp4 230
filesrc location=${DATA}/video/sports2d/demo.mp4 ! decodebin ! videoconvert ! poseestimate
  ! skelretarget target-model=default ! smplposegen ! smplrender background=#40506a
  ! video/x-raw,width=640,height=480 ! queue max-size-buffers=4 ! videoconvert ! video/x-raw,format=I420
  ! x264enc speed-preset=veryfast ! mp4mux ! filesink location=${OUT}/sports2d_body.mp4

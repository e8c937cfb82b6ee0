# Pose estimation on a real video (Sports2D, 230 frames): BlazePose landmarks and person mask
# drawn over the frames, written as VP8/WebM at half size.
# expect: sports2d_overlay.webm 230
filesrc location=${DATA}/video/sports2d/demo.mp4 ! decodebin ! videoconvert ! poseestimate mask=blazepose
  ! skeletonoverlay region=true ! videoconvert ! videoscale ! video/x-raw,width=884,height=498
  ! vp8enc deadline=1 cpu-used=8 ! webmmux ! filesink location=${OUT}/sports2d_overlay.webm

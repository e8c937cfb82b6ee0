# Markers (TRC, 60 fps) to BVH at 30 fps in the body-25 layout, chosen by caps negotiation.
# expect: balancing_30fps.bvh 50
filesrc location=${DATA}/multiview/pose2sim_single/trc/S00_P00_T01_BalancingTrial_0-100.trc ! motionparse
  ! application/x-skeleton,layout=body-25,framerate=30/1 ! skelretarget ! motionenc format=bvh
  ! filesink location=${OUT}/balancing_30fps.bvh

# The CMU hop onto the Pose2Sim man (a real person's markers), in the paper's 17-joint skeleton,
# both BVH and JSON from one pipeline.
# expect: hop_h36m.json 1102
# expect: hop_h36m.bvh 1102
filesrc location=${DATA}/mocap/cmu/131_03.bvh ! motionparse layout=h36m-17
  ! skelretarget target-skeleton=${DATA}/multiview/pose2sim_single/trc/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc
  ! tee name=t
  t. ! queue ! motionenc format=json ! filesink location=${OUT}/hop_h36m.json
  t. ! queue ! motionenc format=bvh ! filesink location=${OUT}/hop_h36m.bvh

# Motion capture to body-model poses: retarget onto the built body model's skeleton, fit the
# model (with its learned pose prior), write the body-pose JSON.
# expect: walk_poses.json 994
filesrc location=${DATA}/mocap/cmu/131_01.bvh ! motionparse ! skelretarget target-model=default
  ! smplposegen ! motionenc ! filesink location=${OUT}/walk_poses.json

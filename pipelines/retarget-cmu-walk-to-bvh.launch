# The CMU start-walk-stop (subject 131) on the MakeHuman default body, written as BVH.
# expect: walk_makehuman.bvh 994
filesrc location=${DATA}/mocap/cmu/131_01.bvh ! motionparse
  ! skelretarget target-skeleton=${DATA}/makehuman/makehuman/data/poses/tpose.bvh
  ! motionenc format=bvh ! filesink location=${OUT}/walk_makehuman.bvh

# Autoplugging: typefind recognises the BVH and decodebin plugs motionparse.
# expect: walk_autoplugged.json 343
filesrc location=${DATA}/mocap/cmu/02_01.bvh ! decodebin caps=application/x-skeleton
  ! motionenc ! filesink location=${OUT}/walk_autoplugged.json

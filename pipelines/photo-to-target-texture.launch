# The target step in one line: a photo of a person, BlazePose landmarks and mask (each frame on
# its own), the body fitted, the photo fused into the UV atlas; the atlas as a PNG and a target
# profile folder (profile.json, texture.png, background.png, fit_view0.jpg) at EOS.
# expect: skier_texture.png 1
filesrc location=${DATA}/images/coco_skier/000000000785.jpg ! jpegdec ! videoconvert
  ! poseestimate tracking=false mask=matte ! uvtexturefuse atlas-size=512 location=${OUT}/skier.target
  ! videoconvert ! pngenc ! filesink location=${OUT}/skier_texture.png

/* The skeleton stream's caps and buffer layout as plain C, for applications written in C that
 * feed or read skeleton streams (skeletonstream.h, the C++ side, includes it):
 *   application/x-skeleton, layout=(string)smpl-24, joints=(int)24, space=(string)world,
 *   framerate=(fraction)30/1
 * one buffer per frame: joints x {x, y, z, confidence} float32 little-endian, world space in
 * metres (+Y up, the floor at y = 0), joints in the layout's order (`actiontransfer layouts`).
 * A frame without a person has all confidences 0 and the GAP flag. */
#ifndef AT_SKELETONSTREAM_CAPS_H
#define AT_SKELETONSTREAM_CAPS_H

#define AT_SKELETON_MEDIA_TYPE "application/x-skeleton"
#define AT_SKELETON_LAYOUTS "{ smpl-24, h36m-17, coco-17, body-25, blazepose-33, cmu-31 }"
#define AT_SKELETON_CAPS                                                                   \
  AT_SKELETON_MEDIA_TYPE ", layout=(string)" AT_SKELETON_LAYOUTS ", joints=(int)[1,64], " \
                         "space=(string){ world, image }, framerate=(fraction)[0/1,MAX]"

/* Bytes per joint in a skeleton buffer. */
#define AT_SKELETON_JOINT_BYTES 16

/* smpl-24, the body model's joints, in order. */
#define AT_SMPL24_JOINTS 24
#define AT_SMPL24_JOINT_NAMES                                                                          \
  "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2", "left_ankle",      \
      "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar", "right_collar", "head", \
      "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist",      \
      "left_hand", "right_hand"

#endif

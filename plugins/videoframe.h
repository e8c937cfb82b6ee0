/* A mapped video frame of one of the packed formats the elements take (RGB, BGR, RGBA, BGRA,
 * RGBx, BGRx) as an RGB cv::Mat: a view of the frame's memory when it already is RGB (clone it
 * to keep it past the unmap), else a converted copy. */
#pragma once

#include <gst/video/video.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

inline cv::Mat at_video_frame_rgb(const GstVideoFrame& f) {
  const GstVideoFormat fmt = GST_VIDEO_FRAME_FORMAT(&f);
  const int channels = fmt == GST_VIDEO_FORMAT_RGB || fmt == GST_VIDEO_FORMAT_BGR ? 3 : 4;
  cv::Mat view(GST_VIDEO_FRAME_HEIGHT(&f), GST_VIDEO_FRAME_WIDTH(&f), CV_8UC(channels), GST_VIDEO_FRAME_PLANE_DATA(&f, 0),
               GST_VIDEO_FRAME_PLANE_STRIDE(&f, 0));
  cv::Mat rgb;
  switch (fmt) {
    case GST_VIDEO_FORMAT_RGB: return view;
    case GST_VIDEO_FORMAT_BGR: cv::cvtColor(view, rgb, cv::COLOR_BGR2RGB); break;
    case GST_VIDEO_FORMAT_RGBA:
    case GST_VIDEO_FORMAT_RGBx: cv::cvtColor(view, rgb, cv::COLOR_RGBA2RGB); break;
    default: cv::cvtColor(view, rgb, cv::COLOR_BGRA2RGB); break;
  }
  return rgb;
}

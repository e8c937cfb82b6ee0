/* Entry point of the loadable plugin module (libgstactiontransfer.so). */
#include "plugin.h"

#ifndef PACKAGE
#define PACKAGE "actiontransfer"
#endif
#define PACKAGE_VERSION_STR "0.1.0"

GST_PLUGIN_DEFINE(GST_VERSION_MAJOR, GST_VERSION_MINOR, actiontransfer,
                  "Motion transfer onto a target person through a 3D body model", actiontransfer_plugin_init,
                  PACKAGE_VERSION_STR, "MIT/X11", "actiontransfer", "https://example.invalid/actiontransfer")

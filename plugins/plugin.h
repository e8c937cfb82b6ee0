#pragma once

#include <gst/gst.h>

G_BEGIN_DECLS
gboolean actiontransfer_plugin_init(GstPlugin* plugin);
/* Registers the plugin inside the current process (the CLI and the tests use this, so they
 * do not depend on GST_PLUGIN_PATH). Call after gst_init(). */
gboolean actiontransfer_register_static(void);
G_END_DECLS

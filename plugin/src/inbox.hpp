// The inbox behind the table's inbox_* members (contracts in comocap_plugin.h).
#pragma once

#include "comocap/comocap_plugin.h"

namespace comocap::plugin {

comocap_result inbox_create(comocap_tracker tracker, const comocap_plugin_inbox_config* config,
                            comocap_plugin_inbox* out_inbox);
void inbox_destroy(comocap_plugin_inbox inbox);
comocap_result inbox_push_ranges(comocap_plugin_inbox inbox, const comocap_range_measurement* ranges,
                                 uint32_t count);
comocap_result inbox_drain(comocap_plugin_inbox inbox, uint32_t* out_delivered, uint32_t* out_refused);
comocap_result inbox_get_stats(comocap_plugin_inbox inbox, comocap_plugin_inbox_stats* out_stats);
const char* inbox_last_error(comocap_plugin_inbox inbox);

}  // namespace comocap::plugin

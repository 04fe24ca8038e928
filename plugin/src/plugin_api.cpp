// The plugin's one exported function and the table behind it. Each published minor version has
// its own static copy of the table that differs only in struct_size and version, so a host sees
// exactly the prefix it negotiated.
#include <cstddef>

#include "comocap/comocap_plugin.h"
#include "inbox.hpp"

namespace {

constexpr uint32_t kMajor = COMOCAP_VERSION_MAJOR(COMOCAP_PLUGIN_API_VERSION);
constexpr uint32_t kMinor = COMOCAP_VERSION_MINOR(COMOCAP_PLUGIN_API_VERSION);
constexpr uint32_t kPatch = COMOCAP_VERSION_PATCH(COMOCAP_PLUGIN_API_VERSION);

// The table's layout, its per-minor sizes, the offset checks and make_table(minor) are generated
// from sdk/api/plugin_table.txt and the headers (scripts/api_registry.py).
#include "plugin_table.inc"

static_assert(sizeof(kSizeOfMinor) / sizeof(kSizeOfMinor[0]) == kMinor + 1,
              "one size per published minor");
static_assert(kSizeOfMinor[kMinor] == sizeof(comocap_plugin_api),
              "the newest minor covers the whole table: a member was added without a new minor");
static_assert(sizeof(kTables) / sizeof(kTables[0]) == kMinor + 1, "one table per published minor");

}  // namespace

extern "C" COMOCAP_PLUGIN_EXPORT comocap_result comocap_plugin_get_api(uint32_t requested_version,
                                                                      const comocap_plugin_api** out_api) {
  if (out_api == nullptr) return COMOCAP_ERROR_INVALID_ARGUMENT;
  *out_api = nullptr;
  if (COMOCAP_VERSION_MAJOR(requested_version) != kMajor) return COMOCAP_ERROR_VERSION_UNSUPPORTED;
  const uint32_t wanted = COMOCAP_VERSION_MINOR(requested_version);
  *out_api = &kTables[wanted < kMinor ? wanted : kMinor];
  return COMOCAP_SUCCESS;
}

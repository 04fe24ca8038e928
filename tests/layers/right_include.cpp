// Compiled against the filter layer only (tests/CMakeLists.txt, layer_boundary_right_include):
// the filter layer's own header and the core layer's, which filter links, are found.
#include "core/limits.hpp"
#include "filter/tracker.hpp"

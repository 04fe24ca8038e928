// Compiled against the filter layer only (tests/CMakeLists.txt, layer_boundary_wrong_include):
// retarget is above filter, so its header must not be found and this must fail to build.
#include "retarget/skeleton.hpp"

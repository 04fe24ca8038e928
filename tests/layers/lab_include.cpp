// Compiled against comocap_core, every layer and what the C API is built from (tests/CMakeLists.txt,
// layer_boundary_lab_include): the lab is in no layer, so its header must not be found and this
// must fail to build.
#include "lab/evaluate.hpp"

// Bindings for the crossbridge module (not yet implemented: registers nothing).
#include "common.hpp"

namespace myoscale::bindings {
void bind_crossbridge(py::module_& /*m*/) {}
}  // namespace myoscale::bindings

// Bindings for the mechanics module (not yet implemented: registers nothing).
#include "common.hpp"

namespace myoscale::bindings {
void bind_mechanics(py::module_& /*m*/) {}
}  // namespace myoscale::bindings

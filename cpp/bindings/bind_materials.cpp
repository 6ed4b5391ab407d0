// Bindings for the materials module (not yet implemented: registers nothing).
#include "common.hpp"

namespace myoscale::bindings {
void bind_materials(py::module_& /*m*/) {}
}  // namespace myoscale::bindings

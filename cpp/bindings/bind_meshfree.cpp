// Bindings for the meshfree module (not yet implemented: registers nothing).
#include "common.hpp"

namespace myoscale::bindings {
void bind_meshfree(py::module_& /*m*/) {}
}  // namespace myoscale::bindings

// Bindings for the fitzhugh_nagumo module (not yet implemented: registers nothing).
#include "common.hpp"

namespace myoscale::bindings {
void bind_fitzhugh_nagumo(py::module_& /*m*/) {}
}  // namespace myoscale::bindings

// Bindings for the linear_solvers module (not yet implemented: registers nothing).
#include "common.hpp"

namespace myoscale::bindings {
void bind_linear_solvers(py::module_& /*m*/) {}
}  // namespace myoscale::bindings

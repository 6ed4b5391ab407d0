// Bindings for the chemistry module (not yet implemented: registers nothing).
#include "common.hpp"

namespace myoscale::bindings {
void bind_chemistry(py::module_& /*m*/) {}
}  // namespace myoscale::bindings

// Bindings for the hodgkin_huxley module (not yet implemented: registers nothing).
#include "common.hpp"

namespace myoscale::bindings {
void bind_hodgkin_huxley(py::module_& /*m*/) {}
}  // namespace myoscale::bindings

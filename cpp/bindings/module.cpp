// The extension module myoscale._core: one binding function per C++ module.
#include <pybind11/pybind11.h>

namespace py = pybind11;

namespace myoscale::bindings {
void bind_core(py::module_& m);              // errors, crossing detector (bind_core.cpp)
void bind_fitzhugh_nagumo(py::module_& m);   // excitation/fitzhugh_nagumo (bind_fitzhugh_nagumo.cpp)
void bind_hodgkin_huxley(py::module_& m);    // excitation/hodgkin_huxley (bind_hodgkin_huxley.cpp)
void bind_chemistry(py::module_& m);         // chemistry/calcium, motor_units (bind_chemistry.cpp)
void bind_crossbridge(py::module_& m);       // crossbridge/huxley (bind_crossbridge.cpp)
void bind_materials(py::module_& m);         // mechanics/materials (bind_materials.cpp)
void bind_meshfree(py::module_& m);          // meshfree: kernels, RK shape functions, SCNI (bind_meshfree.cpp)
void bind_linear_solvers(py::module_& m);    // mechanics/linear_solvers: CHOLMOD, UMFPACK, Krylov (bind_linear_solvers.cpp)
void bind_mechanics(py::module_& m);         // mechanics/assembly, newton: total-Lagrangian RKPM/SCNI solver (bind_mechanics.cpp)
void bind_cable_tree(py::module_& m);        // excitation/cable_tree: neural trees, growth, FHN on trees (bind_cable_tree.cpp)
void bind_monodomain(py::module_& m);        // excitation/monodomain: 3D RK-Galerkin FHN (bind_monodomain.cpp)
void bind_volumetric(py::module_& m);        // mechanics/volumetric: coarse-cell dilatation term for sub-cells (bind_volumetric.cpp)
void bind_homogenization(py::module_& m);    // mechanics/homogenization: RVE averages and A^h (bind_homogenization.cpp)
}  // namespace myoscale::bindings

PYBIND11_MODULE(_core, m) {
    m.doc() = "myoscale C++ core (see SPEC.md for the equations each function implements)";
#ifdef MYOSCALE_VERSION
    m.attr("__version__") = MYOSCALE_VERSION;
#endif
#ifdef MYOSCALE_HAVE_OPENMP
    m.attr("has_openmp") = true;
#else
    m.attr("has_openmp") = false;
#endif
    using namespace myoscale::bindings;
    bind_core(m);  // first: registers the exception types the others throw
    bind_fitzhugh_nagumo(m);
    bind_hodgkin_huxley(m);
    bind_chemistry(m);
    bind_crossbridge(m);
    bind_materials(m);
    bind_meshfree(m);
    bind_linear_solvers(m);
    bind_mechanics(m);
    bind_cable_tree(m);
    bind_monodomain(m);
    bind_volumetric(m);  // after bind_mechanics: takes a MechanicsProblem
    bind_homogenization(m);
}

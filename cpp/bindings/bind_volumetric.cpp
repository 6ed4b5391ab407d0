// Bindings for the volumetric treatment of SCNI sub-cells (mechanics/volumetric.hpp, issue 16):
// a term added to a MechanicsProblem (the problem owns it; clear_terms removes it) and the
// mean-stress shift per sub-cell for the stress output. Python: myoscale.mechanics.solver
// (MechanicsModel(..., volumetric=...)).
#include "common.hpp"
#include "myoscale/mechanics/volumetric.hpp"

namespace myoscale::bindings {

namespace {
using namespace myoscale::mechanics;

std::vector<std::int64_t> cell_node_in(const MechanicsProblem& p, const ArrayI& cell_node) {
    if (cell_node.ndim() != 1 || cell_node.shape(0) != p.n_cells())
        throw InputError("cell_node must have one entry per cell (" + std::to_string(p.n_cells()) + ")");
    return std::vector<std::int64_t>(cell_node.data(), cell_node.data() + cell_node.shape(0));
}
}  // namespace

void bind_volumetric(py::module_& m) {
    m.def("volumetric_split_laws", &volumetric_split_laws,
          "Registry names of the laws with a volumetric split (the ones the volumetric treatment supports).");
    m.def(
        "add_volumetric_term",
        [](MechanicsProblem& p, const ArrayI& cell_node) {
            p.add_term(std::make_shared<VolumetricTerm>(p.model(), p.materials(), cell_node_in(p, cell_node)));
        },
        py::arg("problem"), py::arg("cell_node"),
        "Add the coarse-cell dilatation term (volumetric.hpp) to the problem; InputError for a law "
        "without a volumetric split.");
    m.def(
        "volumetric_pressure_shift",
        [](const MechanicsProblem& p, const ArrayI& cell_node, const ArrayD& u) {
            const VolumetricTerm t(p.model(), p.materials(), cell_node_in(p, cell_node));
            if (u.size() != 3 * p.n_nodes()) throw InputError("u must have 3 n_nodes entries");
            return to_numpy(t.pressure_shift(Eigen::Map<const VectorXd>(u.data(), u.size())));
        },
        py::arg("problem"), py::arg("cell_node"), py::arg("u"),
        "Per sub-cell U'_c(J_bar_c) - U'_L(J_L) (N/cm^2): the mean Cauchy stress shift of the treatment.");
}

}  // namespace myoscale::bindings

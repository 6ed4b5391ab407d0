// Shared test fixture: the 4 x 3 x 3-node SCNI block (spacing 0.5, d = 1.5, box
// cells with 2 x 2 Gauss points per face) the mechanics tests build their
// problems on. Boundary conditions and loads stay with each test.
#pragma once
#include <memory>
#include <vector>

#include "myoscale/mechanics/assembly.hpp"
#include "myoscale/meshfree/scni.hpp"
#include "myoscale/meshfree/shape_functions.hpp"

namespace myoscale::test {

struct ScniBlock {
    std::vector<double> nodes;                          ///< n x 3, C order (x slowest)
    std::unique_ptr<meshfree::ReproducingKernel> rk;
    meshfree::CellFaces faces;
    mechanics::ScniModel model;                         ///< gradients and volumes (labels: the test's)
    Index n() const { return static_cast<Index>(nodes.size() / 3); }
};

inline ScniBlock make_scni_block() {
    ScniBlock b;
    const Index nx = 4, ny = 3, nz = 3, n = nx * ny * nz;
    for (Index i = 0; i < nx; ++i)
        for (Index j = 0; j < ny; ++j)
            for (Index k = 0; k < nz; ++k) b.nodes.insert(b.nodes.end(), {0.5 * i, 0.5 * j, 0.5 * k});
    const std::vector<double> support(3 * n, 0.75);
    b.rk = std::make_unique<meshfree::ReproducingKernel>(b.nodes.data(), support.data(), n, 3,
                                                         meshfree::RKParameters{});
    meshfree::BoxGrid g;
    g.shape = {nx, ny, nz};
    g.spacing = {0.5, 0.5, 0.5};
    b.faces = meshfree::box_cell_faces(g, 2);
    b.model.gradients = meshfree::smoothed_gradients(*b.rk, b.faces, 1);
    b.model.volumes = b.faces.volumes;
    return b;
}

}  // namespace myoscale::test

#include "myoscale/meshfree/voronoi.hpp"
#include "myoscale/core/errors.hpp"
namespace myoscale::meshfree {
CellFaces voronoi_cell_faces(const VoronoiInput&) { throw InputError("voronoi: in progress"); }
}

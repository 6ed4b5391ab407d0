// Helpers shared by the binding files: NumPy array types and shape checks.
//
// Arrays come in as C-contiguous float64 (converted if needed; the Python
// layer has already checked dtype and shape and given a clear message) and go
// out as freshly allocated NumPy arrays.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/types.hpp"
#include "myoscale/mechanics/linear_solvers.hpp"

namespace myoscale::bindings {

namespace py = pybind11;

/// LinearSolverOptions from the bound options object (_core.LinearSolverOptions) or a
/// dict of its fields (InputError naming an unknown field or a wrong type); shared by
/// the linear-solver and mechanics bindings.
mechanics::LinearSolverOptions linear_solver_options_from(py::handle options);

using ArrayD = py::array_t<double, py::array::c_style | py::array::forcecast>;
using ArrayI = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>;

/// Require a 1D array; returns its length.
inline Index require_1d(const ArrayD& a, const char* name) {
    if (a.ndim() != 1)
        throw InputError(std::string(name) + " must be a 1D array, got " + std::to_string(a.ndim()) +
                         " dimensions");
    return static_cast<Index>(a.shape(0));
}

/// Require a 2D array with `cols` columns (cols < 0: any); returns the row count.
inline Index require_2d(const ArrayD& a, const char* name, Index cols = -1) {
    if (a.ndim() != 2)
        throw InputError(std::string(name) + " must be a 2D array, got " + std::to_string(a.ndim()) +
                         " dimensions");
    if (cols >= 0 && a.shape(1) != cols)
        throw InputError(std::string(name) + " must have " + std::to_string(cols) + " columns, got " +
                         std::to_string(a.shape(1)));
    return static_cast<Index>(a.shape(0));
}

/// Copy a std::vector into a new 1D NumPy array.
template <class T>
py::array_t<T> to_numpy(const std::vector<T>& v) {
    py::array_t<T> out(static_cast<py::ssize_t>(v.size()));
    std::copy(v.begin(), v.end(), out.mutable_data());
    return out;
}

/// Copy an Eigen vector into a new 1D NumPy array.
inline py::array_t<double> to_numpy(const VectorXd& v) {
    py::array_t<double> out(static_cast<py::ssize_t>(v.size()));
    std::copy(v.data(), v.data() + v.size(), out.mutable_data());
    return out;
}

/// Copy a row-major Eigen matrix into a new 2D NumPy array.
inline py::array_t<double> to_numpy(const RowMatrixXd& m) {
    py::array_t<double> out({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
    std::copy(m.data(), m.data() + m.size(), out.mutable_data());
    return out;
}

}  // namespace myoscale::bindings

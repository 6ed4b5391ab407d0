// Eigen aliases used across the core. Arrays cross the C++/Python boundary as
// contiguous row-major NumPy arrays, so 2D arrays here are row-major too.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <cstdint>

namespace myoscale {

using Index = Eigen::Index;
using VectorXd = Eigen::VectorXd;
using VectorXi = Eigen::Matrix<std::int64_t, Eigen::Dynamic, 1>;
using MatrixXd = Eigen::MatrixXd;
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using SparseMatrixCSR = Eigen::SparseMatrix<double, Eigen::RowMajor, std::int64_t>;
using SparseMatrixCSC = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

}  // namespace myoscale

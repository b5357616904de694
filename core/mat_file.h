#pragma once
// MATLAB .mat files through libmatio: read named real double matrices.

#include <Eigen/Core>

#include <string>
#include <vector>

namespace wsnerf {

// Reads variable `name` (real, numeric, 2-D) as a double matrix of its MATLAB shape.
// Throws FileError naming the file and the variable when absent or of another kind.
Eigen::MatrixXd ReadMatMatrix(const std::string& path, const std::string& name);
std::vector<std::string> ListMatVariables(const std::string& path);

}  // namespace wsnerf

#pragma once
// Real spherical harmonics of a unit direction, degree 1..4 (degree^2 coefficients; degree 4 =
// 16), with the constants and sign conventions of tiny-cuda-nn's SphericalHarmonics encoding
// (tcnn maps its [0,1] input by 2d-1 first; we take the unit direction directly). Plain libtorch
// ops (cheap: evaluated per ray, not per sample), differentiable w.r.t. the direction.

#include <ATen/ATen.h>

namespace wsnerf {

// directions: [N,3] unit vectors (not normalized here). Returns [N, degree^2].
at::Tensor SphericalHarmonics(const at::Tensor& directions, int degree);

}  // namespace wsnerf

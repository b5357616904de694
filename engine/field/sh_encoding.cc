#include "engine/field/sh_encoding.h"

#include "core/error.h"

#include <vector>

namespace wsnerf {

at::Tensor SphericalHarmonics(const at::Tensor& directions, int degree) {
  WSNERF_USER_CHECK(degree >= 1 && degree <= 4, "spherical harmonics: degree must be in [1, 4], got ",
                    degree);
  WSNERF_CHECK(directions.dim() == 2 && directions.size(1) == 3, "directions must be [N,3]");
  const at::Tensor x = directions.select(1, 0);
  const at::Tensor y = directions.select(1, 1);
  const at::Tensor z = directions.select(1, 2);
  std::vector<at::Tensor> out;
  out.reserve(degree * degree);
  // Constants and signs of tiny-cuda-nn's sh_enc (common_device.h).
  out.push_back(at::full_like(x, 0.28209479177387814));
  if (degree > 1) {
    out.push_back(-0.48860251190291987 * y);
    out.push_back(0.48860251190291987 * z);
    out.push_back(-0.48860251190291987 * x);
  }
  if (degree > 2) {
    const at::Tensor xy = x * y, xz = x * z, yz = y * z, x2 = x * x, y2 = y * y, z2 = z * z;
    out.push_back(1.0925484305920792 * xy);
    out.push_back(-1.0925484305920792 * yz);
    out.push_back(0.94617469575755997 * z2 - 0.31539156525251999);
    out.push_back(-1.0925484305920792 * xz);
    out.push_back(0.54627421529603959 * x2 - 0.54627421529603959 * y2);
    if (degree > 3) {
      out.push_back(0.59004358992664352 * y * (-3.0 * x2 + y2));
      out.push_back(2.8906114426405538 * xy * z);
      out.push_back(0.45704579946446572 * y * (1.0 - 5.0 * z2));
      out.push_back(0.3731763325901154 * z * (5.0 * z2 - 3.0));
      out.push_back(0.45704579946446572 * x * (1.0 - 5.0 * z2));
      out.push_back(1.4453057213202769 * z * (x2 - y2));
      out.push_back(0.59004358992664352 * x * (-x2 + 3.0 * y2));
    }
  }
  return at::stack(out, 1);
}

}  // namespace wsnerf

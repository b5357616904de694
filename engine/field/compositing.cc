#include "engine/field/compositing.h"

#include "core/error.h"

#include <ATen/Parallel.h>
#include <torch/csrc/autograd/custom_function.h>

#include <cmath>

namespace wsnerf {
namespace {

void CheckInputs(const at::Tensor& sigma, const at::Tensor& rgb, const at::Tensor& t,
                 const at::Tensor& dt, const at::Tensor& ray_offsets) {
  WSNERF_CHECK(sigma.dim() == 1, "sigma must be [M]");
  const int64_t m = sigma.size(0);
  WSNERF_CHECK(rgb.dim() == 2 && rgb.size(0) == m && rgb.size(1) == 3, "rgb must be [M,3]");
  WSNERF_CHECK(t.dim() == 1 && t.size(0) == m, "t must be [M]");
  WSNERF_CHECK(dt.dim() == 1 && dt.size(0) == m, "dt must be [M]");
  WSNERF_CHECK(ray_offsets.dim() == 1 && ray_offsets.size(0) >= 1 &&
                   ray_offsets.scalar_type() == at::kLong,
               "ray_offsets must be int64 [R+1]");
  WSNERF_CHECK(rgb.scalar_type() == sigma.scalar_type() && t.scalar_type() == sigma.scalar_type() &&
                   dt.scalar_type() == sigma.scalar_type(),
               "sigma, rgb, t and dt must share a dtype");
}

template <typename scalar_t>
void ForwardKernel(const at::Tensor& sigma, const at::Tensor& rgb, const at::Tensor& t,
                   const at::Tensor& dt, const at::Tensor& offsets, at::Tensor& out_rgb,
                   at::Tensor& out_depth, at::Tensor& out_acc, at::Tensor& out_w) {
  const int64_t num_rays = offsets.size(0) - 1;
  const scalar_t* s = sigma.data_ptr<scalar_t>();
  const scalar_t* c = rgb.data_ptr<scalar_t>();
  const scalar_t* tt = t.data_ptr<scalar_t>();
  const scalar_t* d = dt.data_ptr<scalar_t>();
  const int64_t* off = offsets.data_ptr<int64_t>();
  scalar_t* orgb = out_rgb.data_ptr<scalar_t>();
  scalar_t* odepth = out_depth.data_ptr<scalar_t>();
  scalar_t* oacc = out_acc.data_ptr<scalar_t>();
  scalar_t* ow = out_w.data_ptr<scalar_t>();
  at::parallel_for(0, num_rays, 256, [&](int64_t begin, int64_t end) {
    for (int64_t r = begin; r < end; ++r) {
      double trans = 1, acc = 0, depth = 0, cr = 0, cg = 0, cb = 0;
      for (int64_t i = off[r]; i < off[r + 1]; ++i) {
        const double e = std::exp(-(s[i] * d[i]));  // exp in the input precision
        const double w = trans * (1 - e);
        acc += w;
        depth += w * tt[i];
        cr += w * c[3 * i];
        cg += w * c[3 * i + 1];
        cb += w * c[3 * i + 2];
        ow[i] = scalar_t(w);
        trans *= e;
      }
      orgb[3 * r] = scalar_t(cr);
      orgb[3 * r + 1] = scalar_t(cg);
      orgb[3 * r + 2] = scalar_t(cb);
      odepth[r] = scalar_t(depth);
      oacc[r] = scalar_t(acc);
    }
  });
}

// Per ray, with v_i = (c_i, t_i, 1) and g the output gradients:
//   dL/dtau_i = T_{i+1} (g . v_i) - sum_{j>i} w_j (g . v_j).
// One pass, no exp: T_{i+1} = T_i - w_i from the saved weights, and the suffix sum is
// total - inclusive prefix with total = g . (rgb, depth, acc) from the saved outputs (double).
template <typename scalar_t>
void BackwardKernel(const at::Tensor& sigma, const at::Tensor& rgb, const at::Tensor& t,
                    const at::Tensor& dt, const at::Tensor& offsets, const at::Tensor& weights,
                    const at::Tensor& out_rgb, const at::Tensor& out_depth,
                    const at::Tensor& out_acc, const at::Tensor& g_rgb, const at::Tensor& g_depth,
                    const at::Tensor& g_acc, at::Tensor& gs, at::Tensor& gc, at::Tensor& gt,
                    at::Tensor& gdt) {
  const int64_t num_rays = offsets.size(0) - 1;
  const scalar_t* s = sigma.data_ptr<scalar_t>();
  const scalar_t* c = rgb.data_ptr<scalar_t>();
  const scalar_t* tt = t.data_ptr<scalar_t>();
  const scalar_t* d = dt.data_ptr<scalar_t>();
  const scalar_t* ws = weights.data_ptr<scalar_t>();
  const scalar_t* orgb = out_rgb.data_ptr<scalar_t>();
  const scalar_t* odepth = out_depth.data_ptr<scalar_t>();
  const scalar_t* oacc = out_acc.data_ptr<scalar_t>();
  const int64_t* off = offsets.data_ptr<int64_t>();
  const scalar_t* grgb = g_rgb.data_ptr<scalar_t>();
  const scalar_t* gdepth = g_depth.data_ptr<scalar_t>();
  const scalar_t* gacc = g_acc.data_ptr<scalar_t>();
  scalar_t* os = gs.data_ptr<scalar_t>();
  scalar_t* oc = gc.data_ptr<scalar_t>();
  scalar_t* ot = gt.data_ptr<scalar_t>();
  scalar_t* odt = gdt.data_ptr<scalar_t>();
  at::parallel_for(0, num_rays, 256, [&](int64_t begin, int64_t end) {
    for (int64_t r = begin; r < end; ++r) {
      const double g0 = grgb[3 * r], g1 = grgb[3 * r + 1], g2 = grgb[3 * r + 2];
      const double gd = gdepth[r], ga = gacc[r];
      const double total = g0 * orgb[3 * r] + g1 * orgb[3 * r + 1] + g2 * orgb[3 * r + 2] +
                           gd * odepth[r] + ga * oacc[r];
      double prefix = 0, trans = 1;
      for (int64_t i = off[r]; i < off[r + 1]; ++i) {
        const double w = ws[i];
        const double v = g0 * c[3 * i] + g1 * c[3 * i + 1] + g2 * c[3 * i + 2] + gd * tt[i] + ga;
        prefix += w * v;
        const double next = trans - w;
        const double dtau = next * v - (total - prefix);
        os[i] = scalar_t(dtau * d[i]);
        odt[i] = scalar_t(dtau * s[i]);
        oc[3 * i] = scalar_t(w * g0);
        oc[3 * i + 1] = scalar_t(w * g1);
        oc[3 * i + 2] = scalar_t(w * g2);
        ot[i] = scalar_t(w * gd);
        trans = next;
      }
    }
  });
}

class CompositeFunction : public torch::autograd::Function<CompositeFunction> {
 public:
  static torch::autograd::variable_list forward(torch::autograd::AutogradContext* ctx,
                                                const at::Tensor& sigma, const at::Tensor& rgb,
                                                const at::Tensor& t, const at::Tensor& dt,
                                                const at::Tensor& ray_offsets) {
    at::Tensor s = sigma.contiguous(), c = rgb.contiguous(), tt = t.contiguous(),
               d = dt.contiguous(), off = ray_offsets.contiguous();
    const int64_t num_rays = off.size(0) - 1;
    at::Tensor out_rgb = at::empty({num_rays, 3}, s.options());
    at::Tensor out_depth = at::empty({num_rays}, s.options());
    at::Tensor out_acc = at::empty({num_rays}, s.options());
    at::Tensor out_w = at::empty_like(s);
    AT_DISPATCH_FLOATING_TYPES(s.scalar_type(), "CompositeForward", [&] {
      ForwardKernel<scalar_t>(s, c, tt, d, off, out_rgb, out_depth, out_acc, out_w);
    });
    ctx->save_for_backward({s, c, tt, d, off, out_w, out_rgb, out_depth, out_acc});
    ctx->mark_non_differentiable({out_w});
    return {out_rgb, out_depth, out_acc, out_w};
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const at::Tensor &s = saved[0], &c = saved[1], &tt = saved[2], &d = saved[3], &off = saved[4];
    const int64_t num_rays = off.size(0) - 1;
    at::Tensor g_rgb = grads[0].defined() ? grads[0].contiguous()
                                          : at::zeros({num_rays, 3}, s.options());
    at::Tensor g_depth = grads[1].defined() ? grads[1].contiguous()
                                            : at::zeros({num_rays}, s.options());
    at::Tensor g_acc = grads[2].defined() ? grads[2].contiguous()
                                          : at::zeros({num_rays}, s.options());
    at::Tensor gs = at::empty_like(s), gc = at::empty_like(c), gt = at::empty_like(tt),
               gdt = at::empty_like(d);
    AT_DISPATCH_FLOATING_TYPES(s.scalar_type(), "CompositeBackward", [&] {
      BackwardKernel<scalar_t>(s, c, tt, d, off, saved[5], saved[6], saved[7], saved[8], g_rgb,
                               g_depth, g_acc, gs, gc, gt, gdt);
    });
    return {gs, gc, gt, gdt, at::Tensor()};
  }
};

}  // namespace

CompositeOutput Composite(const at::Tensor& sigma, const at::Tensor& rgb, const at::Tensor& t,
                          const at::Tensor& dt, const at::Tensor& ray_offsets) {
  CheckInputs(sigma, rgb, t, dt, ray_offsets);
  if (!sigma.device().is_cpu()) {
    // Non-CPU devices: the generic-ATen reference (same values and gradients).
    const int64_t num_rays = ray_offsets.size(0) - 1;
    at::Tensor counts = ray_offsets.slice(0, 1) - ray_offsets.slice(0, 0, num_rays);
    at::Tensor ray_indices = at::repeat_interleave(
        at::arange(num_rays, ray_offsets.options()), counts);
    return CompositeReference(sigma, rgb, t, dt, ray_indices, ray_offsets);
  }
  auto outs = CompositeFunction::apply(sigma, rgb, t, dt, ray_offsets);
  return {outs[0], outs[1], outs[2], outs[3]};
}

CompositeOutput CompositeReference(const at::Tensor& sigma, const at::Tensor& rgb,
                                   const at::Tensor& t, const at::Tensor& dt,
                                   const at::Tensor& ray_indices,
                                   const at::Tensor& ray_offsets) {
  CheckInputs(sigma, rgb, t, dt, ray_offsets);
  const int64_t num_rays = ray_offsets.size(0) - 1;
  at::Tensor tau = sigma * dt;
  // Exclusive cumulative sum within each ray: global inclusive cumsum minus the ray's start.
  at::Tensor cs = at::cumsum(tau, 0);
  at::Tensor excl = cs - tau;
  at::Tensor starts = ray_offsets.slice(0, 0, num_rays);
  at::Tensor counts = ray_offsets.slice(0, 1) - starts;
  at::Tensor nonempty = counts > 0;
  at::Tensor safe_starts = at::where(nonempty, starts, at::zeros_like(starts));
  at::Tensor base = excl.numel() > 0 ? excl.index_select(0, safe_starts)
                                     : at::zeros({num_rays}, tau.options());
  at::Tensor trans = at::exp(-(excl - base.index_select(0, ray_indices)));
  at::Tensor weights = trans * (1 - at::exp(-tau));
  at::Tensor out_rgb = at::zeros({num_rays, 3}, rgb.options())
                           .index_add(0, ray_indices, weights.unsqueeze(1) * rgb);
  at::Tensor out_depth = at::zeros({num_rays}, t.options()).index_add(0, ray_indices, weights * t);
  at::Tensor out_acc = at::zeros({num_rays}, t.options()).index_add(0, ray_indices, weights);
  return {out_rgb, out_depth, out_acc, weights};
}

}  // namespace wsnerf

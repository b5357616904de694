#include "networks/deblur_validation.h"

#include <map>
#include <string>
#include <vector>

#include "metrics/psnr.h"
#include "networks/deblur_common.h"
#include "networks/proxy_degradation.h"

namespace wsnerf::deblur {

Json Validate(const DeblurData& data, NafNetImpl& n0, NafNetImpl& ng,
              const DeblurTrainingOptions& o, uint64_t seed, double* seconds) {
  const auto start = Clock::now();
  const bool bootstrap = o.render_input == RenderInput::kBootstrap;
  std::vector<std::string> columns = {"blurry", "n0", "ng_proxy", "ng_blurry"};
  if (bootstrap) columns.push_back("ng_bootstrap");
  std::map<std::string, std::map<std::string, double>> sums;  // split ("all") -> column -> sum
  std::map<std::string, int> counts;
  Json per_view = Json::array();
  for (int index : data.validation) {
    const DeblurView& v = data.views[index];
    const at::Tensor blurry = v.blurry.permute({1, 2, 0}).contiguous();
    const at::Tensor gt = v.sharp.permute({1, 2, 0}).contiguous();
    // A fixed proxy per view (drawn from the training distribution) keeps results comparable.
    const at::Tensor proxy =
        ProxyRender(v.sharp.unsqueeze(0), o.proxy, StreamSeed(seed, 99, index))[0].permute(
            {1, 2, 0});
    std::map<std::string, double> psnr;
    psnr["blurry"] = Psnr(blurry, gt);
    psnr["n0"] = Psnr(RunNafNet(n0, blurry), gt);
    psnr["ng_proxy"] = Psnr(RunNafNet(ng, blurry, proxy), gt);
    psnr["ng_blurry"] = Psnr(RunNafNet(ng, blurry, blurry), gt);
    if (bootstrap)
      psnr["ng_bootstrap"] = Psnr(RunNafNet(ng, blurry, v.render.permute({1, 2, 0})), gt);
    psnr["proxy_input"] = Psnr(proxy, gt);
    Json row = {{"split", v.split}, {"scene", v.scene}, {"view", v.name}};
    for (const auto& [k, value] : psnr) {
      row[k] = value;
      sums["all"][k] += value;
      sums[v.split][k] += value;
    }
    counts["all"]++;
    counts[v.split]++;
    per_view.push_back(row);
  }
  Json mean = Json::object(), per_split = Json::object();
  for (const auto& [split, columns_sum] : sums) {
    Json m = Json::object();
    for (const auto& [k, value] : columns_sum) m[k] = value / counts[split];
    m["views"] = counts[split];
    (split == "all" ? mean : per_split[split]) = m;
  }
  *seconds = Seconds(start);
  return Json{{"rule", "every " + std::to_string(o.validation_every) +
                           "-th training view of each training scene (positions k-1, 2k-1, ... "
                           "of its sorted training views); test scenes are not read"},
              {"metric", "psnr (pooled MSE, float outputs clamped to [0,1], full images)"},
              {"columns", columns},
              {"mean", mean},
              {"per_split", per_split},
              {"per_view", per_view}};
}

}  // namespace wsnerf::deblur

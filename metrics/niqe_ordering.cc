#include "metrics/niqe_ordering.h"

#include <algorithm>
#include <limits>

#include "core/image_io.h"
#include "metrics/image_set.h"

namespace wsnerf {

int NiqeOrdering::Ordered() const {
  return static_cast<int>(std::count_if(views.begin(), views.end(),
                                        [](const NiqeOrderingView& v) { return v.sharp < v.blurry; }));
}

double NiqeOrdering::MinMargin() const {
  double margin = std::numeric_limits<double>::infinity();
  for (const NiqeOrderingView& v : views) margin = std::min(margin, v.blurry - v.sharp);
  return margin;
}

Json NiqeOrdering::ToJson() const {
  Json per_view = Json::object();
  double sharp_sum = 0, blurry_sum = 0;
  for (const NiqeOrderingView& v : views) {
    per_view[v.stem] = {{"sharp", v.sharp}, {"blurry", v.blurry}};
    sharp_sum += v.sharp;
    blurry_sum += v.blurry;
  }
  const double n = std::max<double>(1.0, static_cast<double>(views.size()));
  return {{"views", views.size()},
          {"sharp_below_blurry", Ordered()},
          {"all_ordered", AllOrdered()},
          {"min_margin", views.empty() ? 0.0 : MinMargin()},
          {"mean_sharp", sharp_sum / n},
          {"mean_blurry", blurry_sum / n},
          {"per_view", per_view}};
}

NiqeOrdering CheckNiqeOrdering(const std::string& sharp_dir, const std::string& blurry_dir,
                               const NiqeModel& model, const NiqeOptions& options) {
  NiqeOrdering out;
  for (const ImagePair& pair : PairImagesByStem(sharp_dir, blurry_dir)) {
    NiqeOrderingView v;
    v.stem = pair.stem;
    v.sharp = Niqe(ToSrgb(ReadImage(pair.pred_path)).data, model, options);
    v.blurry = Niqe(ToSrgb(ReadImage(pair.gt_path)).data, model, options);
    out.views.push_back(v);
  }
  return out;
}

}  // namespace wsnerf

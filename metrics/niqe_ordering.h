#pragma once
// Whether a NIQE model ranks a folder of sharp views above (lower NIQE than) the blurry views of
// the same stems, view by view. NIQE is only a ranking of naturalness: on small synthetic views
// a pristine model may prefer blur and noise to clean aliased detail (the official 96-px model
// does on our real-like split, datasets/README.md), so a table that scores renders by NIQE first
// checks the model on the split's own sharp and blurry views.

#include <string>
#include <vector>

#include "core/json_config.h"
#include "metrics/niqe.h"

namespace wsnerf {

struct NiqeOrderingView {
  std::string stem;
  double sharp = 0, blurry = 0;  // NIQE, lower = more natural
};

struct NiqeOrdering {
  std::vector<NiqeOrderingView> views;
  int Ordered() const;         // views with sharp < blurry
  bool AllOrdered() const { return !views.empty() && Ordered() == static_cast<int>(views.size()); }
  double MinMargin() const;    // min over views of blurry - sharp (negative: inverted somewhere)
  Json ToJson() const;         // counts, margin and every view
};

// Pairs sharp_dir and blurry_dir by stem (metrics/image_set.h; a stem on one side only is a
// UserError) and scores both with `model` at `options`.
NiqeOrdering CheckNiqeOrdering(const std::string& sharp_dir, const std::string& blurry_dir,
                               const NiqeModel& model, const NiqeOptions& options);

}  // namespace wsnerf

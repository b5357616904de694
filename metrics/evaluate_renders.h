#pragma once
// The evaluation of a run's saved test renders: every render file is read back (the PNG a user
// would evaluate, not the float render), scored against its ground-truth file under one
// protocol, and both files are hashed, so results.json can prove which pixels gave its numbers.

#include <string>
#include <vector>

#include "core/json_config.h"
#include "metrics/protocol.h"

namespace wsnerf {

struct RenderedView {
  std::string name;         // the view's name: the per-image key in results.json
  std::string render_path;  // the saved render
  std::string gt_path;      // its ground truth; read only when the protocol needs a reference
};

struct RenderEvaluation {
  Json summary;        // EvaluationSummary::ToJson(): metrics, mean, per_image, weights
  Json render_sha256;  // name -> sha256 of the render file
  Json gt_sha256;      // name -> sha256 of the GT file (empty without a reference)
  double seconds = 0;  // reading, scoring and hashing
};

// Throws FileError naming the render (or GT) file whose image cannot be read or scored.
RenderEvaluation EvaluateRenders(const MetricEvaluator& evaluator,
                                 const std::vector<RenderedView>& views);

}  // namespace wsnerf

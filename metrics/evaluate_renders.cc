#include "metrics/evaluate_renders.h"

#include <chrono>

#include "core/error.h"
#include "core/image_io.h"
#include "core/sha256.h"

namespace wsnerf {
namespace {

Image ReadSrgbImage(const std::string& path) { return ToSrgb(ReadImage(path)); }

}  // namespace

RenderEvaluation EvaluateRenders(const MetricEvaluator& evaluator,
                                 const std::vector<RenderedView>& views) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  RenderEvaluation out;
  out.render_sha256 = Json::object();
  out.gt_sha256 = Json::object();
  EvaluationSummary summary(evaluator);
  for (const RenderedView& view : views) {
    const Image pred = ReadSrgbImage(view.render_path);
    out.render_sha256[view.name] = Sha256File(view.render_path);
    try {
      if (evaluator.protocol().needs_reference) {
        const Image gt = ReadSrgbImage(view.gt_path);
        out.gt_sha256[view.name] = Sha256File(view.gt_path);
        summary.Add(view.name, evaluator.Evaluate(pred, &gt));
      } else {
        summary.Add(view.name, evaluator.Evaluate(pred, nullptr));
      }
    } catch (const FileError&) {
      throw;
    } catch (const UserError& e) {  // e.g. sizes differ: say which files
      const bool with_gt = evaluator.protocol().needs_reference;
      throw FileError(view.render_path,
                      std::string(e.what()) + (with_gt ? " (ground truth " + view.gt_path + ")" : ""));
    }
  }
  out.summary = summary.ToJson();
  out.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return out;
}

}  // namespace wsnerf

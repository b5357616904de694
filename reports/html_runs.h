#pragma once
// How the HTML report groups, names and orders runs, so that its charts and its image grid
// agree (reports/html_charts.cc, reports/html_images.cc).

#include <algorithm>
#include <string>
#include <vector>

#include "reports/result_store.h"

namespace wsnerf::html {

inline std::string SceneKey(const RunRecord& r) { return r.dataset + "/" + r.scene; }

inline std::string RunLabel(const RunRecord& r) { return r.method + " s" + std::to_string(r.seed); }

// Method display order: Table I's rows (first appearance), then the ablation variants.
inline std::vector<std::string> MethodOrder(const std::vector<RunRecord>& records) {
  std::vector<std::string> plain, variants;
  for (const RunRecord& r : records) {
    auto& list = r.method.find('/') == std::string::npos ? plain : variants;
    if (std::find(list.begin(), list.end(), r.method) == list.end()) list.push_back(r.method);
  }
  plain.insert(plain.end(), variants.begin(), variants.end());
  return plain;
}

}  // namespace wsnerf::html

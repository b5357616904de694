// libFuzzer target: COLMAP sparse models (ReadColmapModel), binary or text. Input: byte 0 picks
// .bin (even) or .txt (odd); the rest is split into cameras / images / points3D by
// wsnerf::fuzz::SplitParts (two uint16 lengths first). An empty points part means no points3D file.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

#include "core/error.h"
#include "core/fuzz_input.h"
#include "datasets/colmap_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const bool binary = data[0] % 2 == 0;
  const std::string ext = binary ? ".bin" : ".txt";
  const std::vector<std::string> parts = wsnerf::fuzz::SplitParts(data + 1, size - 1, 3);
  namespace fs = std::filesystem;
  const std::string dir = wsnerf::fuzz::ScratchDir() + "/model";
  fs::remove_all(dir);
  fs::create_directories(dir);
  wsnerf::fuzz::WriteScratch("model/cameras" + ext, parts[0]);
  wsnerf::fuzz::WriteScratch("model/images" + ext, parts[1]);
  if (!parts[2].empty()) wsnerf::fuzz::WriteScratch("model/points3D" + ext, parts[2]);
  try {
    wsnerf::ColmapModel model = wsnerf::ReadColmapModel(dir);
    // What the pose preprocessing does next with a model that was accepted.
    std::vector<uint32_t> ids;
    for (const auto& [id, im] : model.images) {
      ids.push_back(id);
      try {
        (void)wsnerf::ColmapImageCamera(model, im);
      } catch (const wsnerf::UserError&) {
      }
    }
    std::vector<double> near, far;
    wsnerf::ColmapDepthBounds(model, ids, &near, &far);
  } catch (const wsnerf::UserError&) {
  }
  return 0;
}
